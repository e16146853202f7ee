//! How much of the 4-D load space a set of mudline histories covers: per-channel ranges,
//! the principal-direction variances of the normalised loads, and Mahalanobis distances of
//! other histories against the set. `fom-sim cases --coverage N` prints [`report`] (the
//! figures in LOADS.md).
//!
//! Normalised loads: each channel divided by its standard deviation over the set (the
//! principal fractions are then the eigenvalues of the correlation matrix over 4; a set that
//! filled the space evenly would have four fractions of 25 %). The Mahalanobis distance
//! `√((x − μ)ᵀ Σ⁻¹ (x − μ))` of a sample against a set uses the set's mean and covariance; it
//! does not depend on the channels' units.

use rayon::prelude::*;

use super::excite::{generated_cases, MOMENT_SCALE_NM, SHEAR_SCALE_N};
use super::ood::ood_cases;
use super::{generate, presets, CaseSpec};
use crate::error::Result;
use crate::io::LoadHistory;

/// Fixed scales that keep the accumulated sums near 1 (the results do not depend on them).
const UNIT: [f64; 4] = [
    SHEAR_SCALE_N,
    SHEAR_SCALE_N,
    MOMENT_SCALE_NM,
    MOMENT_SCALE_NM,
];

fn unit_sample(h: &LoadHistory, j: usize) -> [f64; 4] {
    let s = h.sample(j);
    std::array::from_fn(|i| s[i] / UNIT[i])
}

/// Mean and covariance of every sample of a set of histories.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadStats {
    /// Number of samples.
    pub count: usize,
    /// Mean (N, N, N·m, N·m).
    pub mean: [f64; 4],
    /// Population covariance (SI units squared).
    pub cov: [[f64; 4]; 4],
    /// Per-channel minimum (SI).
    pub min: [f64; 4],
    /// Per-channel maximum (SI).
    pub max: [f64; 4],
}

impl LoadStats {
    /// The statistics of all samples of `histories` (two passes: mean, then covariance).
    ///
    /// # Panics
    /// If there are no samples.
    pub fn of<'a>(histories: impl IntoIterator<Item = &'a LoadHistory> + Clone) -> Self {
        let mut count = 0usize;
        let mut sum = [0.0; 4];
        let mut min = [f64::INFINITY; 4];
        let mut max = [f64::NEG_INFINITY; 4];
        for h in histories.clone() {
            for j in 0..h.len() {
                let x = unit_sample(h, j);
                for i in 0..4 {
                    sum[i] += x[i];
                    min[i] = min[i].min(x[i]);
                    max[i] = max[i].max(x[i]);
                }
                count += 1;
            }
        }
        assert!(count > 0, "no samples");
        let mean = sum.map(|s| s / count as f64);
        let mut cov = [[0.0; 4]; 4];
        for h in histories {
            for j in 0..h.len() {
                let x = unit_sample(h, j);
                for a in 0..4 {
                    for b in 0..4 {
                        cov[a][b] += (x[a] - mean[a]) * (x[b] - mean[b]);
                    }
                }
            }
        }
        let mut out = LoadStats {
            count,
            mean: std::array::from_fn(|i| mean[i] * UNIT[i]),
            cov: [[0.0; 4]; 4],
            min: std::array::from_fn(|i| min[i] * UNIT[i]),
            max: std::array::from_fn(|i| max[i] * UNIT[i]),
        };
        for a in 0..4 {
            for b in 0..4 {
                out.cov[a][b] = cov[a][b] / count as f64 * UNIT[a] * UNIT[b];
            }
        }
        out
    }

    /// Shares of the normalised loads' variance along the principal directions, largest
    /// first (eigenvalues of the correlation matrix over 4).
    pub fn principal_fractions(&self) -> [f64; 4] {
        let sd: [f64; 4] = std::array::from_fn(|i| self.cov[i][i].sqrt());
        let corr: [[f64; 4]; 4] =
            std::array::from_fn(|a| std::array::from_fn(|b| self.cov[a][b] / (sd[a] * sd[b])));
        let (mut ev, _) = symmetric_eigen(corr);
        ev.sort_by(|a, b| b.total_cmp(a));
        ev.map(|v| v / 4.0)
    }

    /// The Mahalanobis distance of load sample `x` (SI) from this set.
    pub fn mahalanobis(&self, x: [f64; 4]) -> f64 {
        // In units of the channels' standard deviations, through the correlation matrix's
        // eigen-decomposition (well conditioned whatever the units).
        let sd: [f64; 4] = std::array::from_fn(|i| self.cov[i][i].sqrt());
        let corr: [[f64; 4]; 4] =
            std::array::from_fn(|a| std::array::from_fn(|b| self.cov[a][b] / (sd[a] * sd[b])));
        let (ev, vecs) = symmetric_eigen(corr);
        let z: [f64; 4] = std::array::from_fn(|i| (x[i] - self.mean[i]) / sd[i]);
        let mut d2 = 0.0;
        for k in 0..4 {
            let p: f64 = (0..4).map(|i| vecs[i][k] * z[i]).sum();
            d2 += p * p / ev[k];
        }
        d2.sqrt()
    }

    /// The distances of every sample of `h`.
    pub fn distances(&self, h: &LoadHistory) -> Vec<f64> {
        (0..h.len())
            .map(|j| self.mahalanobis(h.sample(j)))
            .collect()
    }
}

/// Eigenvalues and eigenvectors (columns) of a symmetric 4×4 matrix by cyclic Jacobi
/// rotations, to full double precision.
#[allow(clippy::needless_range_loop)] // index loops mirror the rotation formulas
pub fn symmetric_eigen(a: [[f64; 4]; 4]) -> ([f64; 4], [[f64; 4]; 4]) {
    let mut a = a;
    let mut v = [[0.0; 4]; 4];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _sweep in 0..50 {
        let off: f64 = (0..4)
            .flat_map(|p| ((p + 1)..4).map(move |q| (p, q)))
            .map(|(p, q)| a[p][q] * a[p][q])
            .sum();
        let diag: f64 = (0..4).map(|i| a[i][i] * a[i][i]).sum();
        if off <= 1e-30 * diag.max(f64::MIN_POSITIVE) {
            break;
        }
        for p in 0..4 {
            for q in (p + 1)..4 {
                if a[p][q] == 0.0 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let sign = if theta >= 0.0 { 1.0 } else { -1.0 };
                let t = sign / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..4 {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..4 {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vp, vq) = (row[p], row[q]);
                    row[p] = c * vp - s * vq;
                    row[q] = s * vp + c * vq;
                }
            }
        }
    }
    (std::array::from_fn(|i| a[i][i]), v)
}

/// The `p`-quantile (0 ≤ p ≤ 1) of `values` (nearest rank; sorts a copy).
pub fn quantile(values: &[f64], p: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let k = ((p * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[k - 1]
}

fn histories(cases: &[CaseSpec]) -> Result<Vec<LoadHistory>> {
    cases.par_iter().map(|c| generate(&c.params)).collect()
}

/// The coverage report in Markdown: per-channel ranges, principal fractions, and the
/// Mahalanobis distances of the out-of-distribution set and of the held-out preset against
/// the training presets alone and with `n` generated cases of `duration_s` added.
pub fn report(n: usize, duration_s: f64, first_seed: u64) -> Result<String> {
    let table = presets();
    let train_specs: Vec<CaseSpec> = table
        .cases
        .iter()
        .filter(|c| !c.held_out)
        .cloned()
        .collect();
    let held: Vec<CaseSpec> = table.cases.iter().filter(|c| c.held_out).cloned().collect();
    let all_presets = histories(&table.cases)?;
    let train = histories(&train_specs)?;
    let held_h = histories(&held)?;
    let gen = histories(&generated_cases(n, duration_s, first_seed))?;
    let ood = ood_cases();
    let ood_h = histories(&ood)?;

    let s_presets = LoadStats::of(&all_presets);
    let s_train = LoadStats::of(&train);
    let s_gen = LoadStats::of(&gen);
    let s_both = LoadStats::of(train.iter().chain(&gen));
    let s_ood = LoadStats::of(&ood_h);

    let mut s = String::new();
    s.push_str(&format!(
        "Coverage: the 12 presets (500 s), {n} generated cases (`gen-001`…, seeds {first_seed}…, \
         {duration_s} s) and the {} out-of-distribution cases.\n\n",
        ood.len()
    ));
    s.push_str("| channel | presets min … max | generated min … max | generated / presets (max, min) | OOD min … max |\n");
    s.push_str("|---|---|---|---|---|\n");
    let names = ["fx (MN)", "fy (MN)", "mx (MN·m)", "my (MN·m)"];
    for (i, name) in names.iter().enumerate() {
        s.push_str(&format!(
            "| {} | {:.2} … {:.2} | {:.2} … {:.2} | {:.2}, {:.2} | {:.2} … {:.2} |\n",
            name,
            s_presets.min[i] / 1e6,
            s_presets.max[i] / 1e6,
            s_gen.min[i] / 1e6,
            s_gen.max[i] / 1e6,
            s_gen.max[i] / s_presets.max[i],
            s_gen.min[i] / s_presets.min[i],
            s_ood.min[i] / 1e6,
            s_ood.max[i] / 1e6,
        ));
    }
    s.push_str(
        "\nPrincipal-direction shares of the normalised loads' variance (largest first):\n\n",
    );
    s.push_str("| set | samples | shares |\n|---|---|---|\n");
    for (name, st) in [
        ("12 presets", &s_presets),
        ("11 training presets", &s_train),
        ("generated", &s_gen),
        ("training presets + generated", &s_both),
        ("out-of-distribution set", &s_ood),
    ] {
        let f = st.principal_fractions();
        s.push_str(&format!(
            "| {name} | {} | {:.1} %, {:.1} %, {:.1} %, {:.1} % |\n",
            st.count,
            100.0 * f[0],
            100.0 * f[1],
            100.0 * f[2],
            100.0 * f[3]
        ));
    }
    s.push_str("\nMahalanobis distance of every sample (median / 99th percentile / max) against the training set:\n\n");
    s.push_str(
        "| history | vs 11 training presets | vs training presets + generated |\n|---|---|---|\n",
    );
    let row = |st: &LoadStats, hs: &[&LoadHistory]| {
        let d: Vec<f64> = hs.iter().flat_map(|h| st.distances(h)).collect();
        format!(
            "{:.2} / {:.2} / {:.2}",
            quantile(&d, 0.5),
            quantile(&d, 0.99),
            quantile(&d, 1.0)
        )
    };
    let train_refs: Vec<&LoadHistory> = train.iter().collect();
    let both_refs: Vec<&LoadHistory> = train.iter().chain(&gen).collect();
    s.push_str(&format!(
        "| the reference set itself | {} | {} |\n",
        row(&s_train, &train_refs),
        row(&s_both, &both_refs)
    ));
    for (c, h) in held.iter().zip(&held_h).chain(ood.iter().zip(&ood_h)) {
        s.push_str(&format!(
            "| {} | {} | {} |\n",
            c.name,
            row(&s_train, &[h]),
            row(&s_both, &[h])
        ));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_matches_nalgebra_on_a_random_symmetric_matrix() {
        // Second implementation: nalgebra's symmetric eigen-solver.
        let a = [
            [4.0, 1.0, -0.5, 0.2],
            [1.0, 3.0, 0.7, -0.1],
            [-0.5, 0.7, 2.0, 0.9],
            [0.2, -0.1, 0.9, 0.5],
        ];
        let (mut ev, vecs) = symmetric_eigen(a);
        // A V = V Λ, column by column.
        for k in 0..4 {
            for i in 0..4 {
                let av: f64 = (0..4).map(|j| a[i][j] * vecs[j][k]).sum();
                assert!((av - ev[k] * vecs[i][k]).abs() < 1e-12);
            }
        }
        let m = nalgebra::Matrix4::from_fn(|i, j| a[i][j]);
        let mut want: Vec<f64> = m.symmetric_eigen().eigenvalues.iter().copied().collect();
        want.sort_by(f64::total_cmp);
        ev.sort_by(f64::total_cmp);
        for k in 0..4 {
            assert!((ev[k] - want[k]).abs() < 1e-12, "{ev:?} vs {want:?}");
        }
    }

    #[test]
    fn mahalanobis_of_a_known_gaussian_cloud() {
        // Closed form: for independent channels with variances σ², the distance is
        // √(Σ (x−μ)²/σ²); check it on a set of four ±σ points per channel.
        let mut h = LoadHistory::zeros(8, 1.0);
        let sig = [1e6, 2e6, 3e7, 5e7];
        for k in 0..4 {
            let c = [&mut h.fx, &mut h.fy, &mut h.mx, &mut h.my];
            let ch = c.into_iter().nth(k).unwrap();
            ch[2 * k] = sig[k] * 2f64.sqrt();
            ch[2 * k + 1] = -sig[k] * 2f64.sqrt();
        }
        let st = LoadStats::of([&h]);
        for (k, s) in sig.iter().enumerate() {
            assert!((st.cov[k][k] / (s * s) - 0.5).abs() < 1e-12);
        }
        let x = [1e6, 0.0, 0.0, -5e7];
        let want = ((1.0f64 / 0.5) + (1.0 / 0.5)).sqrt();
        assert!(
            (st.mahalanobis(x) - want).abs() < 1e-9,
            "{}",
            st.mahalanobis(x)
        );
        for f in st.principal_fractions() {
            assert!((f - 0.25).abs() < 1e-12, "{f}");
        }
    }

    #[test]
    fn quantile_is_the_nearest_rank() {
        let v = [5.0, 1.0, 3.0, 2.0, 4.0];
        assert_eq!(quantile(&v, 0.5), 3.0);
        assert_eq!(quantile(&v, 1.0), 5.0);
        assert_eq!(quantile(&v, 0.0), 1.0);
    }
}
