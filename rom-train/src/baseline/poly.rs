//! The static polynomial map: every displacement as a polynomial of the *current* scaled
//! mudline loads (all monomials up to a total degree, 35 terms for degree 3 and 4 channels),
//! fitted by least squares over every time step of the training cases. It has no memory, so
//! it is the bar a dynamic model must clear where the pile responds quasi-statically (loads
//! below 1 Hz, first mode 12.5 Hz). With [`PlayConfig`] its inputs also include play-operator
//! outputs of the loads, which makes it a hysteretic (but still rate-independent) baseline.

use serde::{Deserialize, Serialize};

use super::check_cases;
use super::lstsq::Lstsq;
use crate::data::case::Case;
use crate::data::scaling::Scaling;
use crate::error::Error;
use crate::evaluate::predictor::Predictor;
use crate::model::inertia::Inertia;
use crate::model::play::PlayBank;
use crate::tensor::{gemm, Tensor};

/// Play-operator inputs of the polynomial map (TOML section `[poly.play]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlayConfig {
    /// Thresholds of the operators on each scaled load channel, as fractions of half that
    /// channel's range over the training loads (default eight, log-spaced from 0.01 to 1:
    /// `0.01 · 100^(i/7)`, i = 0…7).
    ///
    /// Measured on the hysteretic presets (Masing unloading, loads ramped over 20 s; fit on
    /// the 11 training cases, steady-state NMSE of `prod-13`): 4 thresholds (0.05–0.4) 45.6 %,
    /// 6 (0.02–0.8) 7.2 %, these 8 0.62 %, against 172 % without play inputs. A Masing soil
    /// is a continuum of such dead bands (an Iwan model), so the map needs thresholds from
    /// the smallest load reversals to the whole swing. On the elastic presets, where there is
    /// no hysteresis, the extra terms cost little (these 8 thresholds 0.0065 %, against
    /// 0.0027 % for the plain cubic).
    pub fractions: Vec<f64>,
    /// Largest total degree of the play outputs within one monomial (default 1: the play
    /// outputs enter linearly and times polynomials of the loads up to `degree − 1`).
    pub degree: usize,
    /// Largest total degree of the loads in a monomial with a play output (default none: up
    /// to `degree − 1`, as `degree` allows; 0: the play outputs enter alone, linearly up to
    /// `degree` of this section) ([`play_terms`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub load_degree: Option<usize>,
    /// Play inputs: 0 (default) one per scaled load channel; `k ≥ 1` the `2k` combinations
    /// of the loads that span the two bending planes ([`crate::model::play::plane_directions`]),
    /// as in the LSTM's `[lstm.play]`.
    #[serde(skip_serializing_if = "crate::config::is_zero")]
    pub directions: usize,
}

impl Default for PlayConfig {
    fn default() -> Self {
        Self {
            fractions: (0..8)
                .map(|i| 0.01 * 100f64.powf(f64::from(i) / 7.0))
                .collect(),
            degree: 1,
            load_degree: None,
            directions: 0,
        }
    }
}

/// Hyperparameters of the polynomial map (TOML section `[poly]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PolyConfig {
    /// Largest total degree of a monomial (default 3).
    pub degree: usize,
    /// Play-operator inputs (default none: the memoryless map of the current loads).
    pub play: Option<PlayConfig>,
    /// Ridge `λ = ridge · rows` on the coefficients of the standardised features (default
    /// 1e-10). The features have mean squares of order one, so `λ` only damps directions of
    /// the regressor matrix whose singular values lie below `1e-5 √rows`, i.e. monomials that
    /// are numerically combinations of others (a load channel constant over the training
    /// cases); everything the data determine is left as least squares leaves it.
    pub ridge: f64,
}

impl Default for PolyConfig {
    fn default() -> Self {
        Self {
            degree: 3,
            play: None,
            ridge: 1e-10,
        }
    }
}

impl PolyConfig {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), Error> {
        if !(self.ridge.is_finite() && self.ridge >= 0.0) {
            return Err(Error::Config(format!(
                "poly: ridge {} must be finite and ≥ 0",
                self.ridge
            )));
        }
        if self.degree > 8 {
            return Err(Error::Config(format!(
                "poly: degree {} is above 8, the largest this map supports",
                self.degree
            )));
        }
        if let Some(p) = &self.play {
            if p.fractions.is_empty() {
                return Err(Error::Config("poly.play: fractions is empty".into()));
            }
            if p.degree > self.degree {
                return Err(Error::Config(format!(
                    "poly.play: degree {} exceeds the map's degree {}",
                    p.degree, self.degree
                )));
            }
        }
        Ok(())
    }
}

/// Exponents of all monomials of `channels` variables with total degree ≤ `degree` whose
/// degree in the variables `from..` is ≤ `tail_degree`, in graded order (degree 0, then 1, …;
/// within a degree, lexicographic from the first channel).
///
/// ```
/// use rom_train::baseline::poly::monomials;
/// assert_eq!(monomials(4, 3, 4, 0).len(), 35); // C(4 + 3, 3)
/// assert_eq!(monomials(2, 2, 2, 0), vec![vec![0, 0], vec![1, 0], vec![0, 1],
///                                        vec![2, 0], vec![1, 1], vec![0, 2]]);
/// ```
pub fn monomials(channels: usize, degree: usize, from: usize, tail_degree: usize) -> Vec<Vec<u8>> {
    /// Appends every exponent vector of `e[c..]` summing to `left`, highest power first.
    fn rec(c: usize, left: usize, e: &mut Vec<u8>, out: &mut Vec<Vec<u8>>) {
        if c + 1 == e.len() {
            e[c] = left as u8;
            out.push(e.clone());
            return;
        }
        for d in (0..=left).rev() {
            e[c] = d as u8;
            rec(c + 1, left - d, e, out);
        }
    }
    let mut out = Vec::new();
    if channels == 0 {
        return vec![Vec::new()];
    }
    for d in 0..=degree {
        rec(0, d, &mut vec![0u8; channels], &mut out);
    }
    out.retain(|e| e.iter().skip(from).map(|&x| usize::from(x)).sum::<usize>() <= tail_degree);
    out
}

/// [`monomials`] without the products of a variable from `from..` (a play output) with loads
/// of total degree above `load_degree` (`None`: no limit beyond `degree`). `Some(0)`: the play
/// outputs enter only on their own, as in a Prandtl–Ishlinskii sum, besides the polynomial of
/// the loads.
///
/// ```
/// use rom_train::baseline::poly::play_terms;
/// // 35 load terms and 8 play outputs: linear alone (43), or also times loads up to degree 2.
/// assert_eq!(play_terms(12, 3, 4, 1, Some(0)).len(), 35 + 8);
/// assert_eq!(play_terms(12, 3, 4, 1, None).len(), 35 + 8 * 15);
/// ```
pub fn play_terms(
    channels: usize,
    degree: usize,
    from: usize,
    tail_degree: usize,
    load_degree: Option<usize>,
) -> Vec<Vec<u8>> {
    let mut out = monomials(channels, degree, from, tail_degree);
    if let Some(limit) = load_degree {
        let sum = |e: &[u8]| e.iter().map(|&x| usize::from(x)).sum::<usize>();
        out.retain(|e| {
            let (head, tail) = e.split_at(from.min(e.len()));
            sum(tail) == 0 || sum(head) <= limit
        });
    }
    out
}

/// Values of the monomials `exps` at the point `v` (`out.len() == exps.len()`; `pows[c]` has
/// room for every power of channel `c` that `exps` uses, plus one).
pub(crate) fn eval_monomials(out: &mut [f64], exps: &[Vec<u8>], v: &[f64], pows: &mut [Vec<f64>]) {
    for (p, x) in pows.iter_mut().zip(v) {
        let mut acc = 1.0;
        for q in p.iter_mut() {
            *q = acc;
            acc *= x;
        }
    }
    for (o, e) in out.iter_mut().zip(exps) {
        *o = e
            .iter()
            .zip(pows.iter())
            .map(|(&k, p)| p[k as usize])
            .product();
    }
}

/// The fitted static polynomial map (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StaticPoly {
    /// The hyperparameters it was fitted with.
    pub config: PolyConfig,
    /// Sample period of the training data (s); the map itself does not depend on it.
    pub dt_s: f64,
    /// Output DOF names (`x1..xN, y1..yN`).
    pub dof_names: Vec<String>,
    /// Load scaling (N, N·m → standardised), fitted on the training loads.
    pub forcing: Scaling,
    /// Play operators on the scaled loads, if configured.
    pub play: Option<PlayBank>,
    /// Output scaling (m → standardised).
    pub output: Scaling,
    /// Monomial exponents over the feature channels (scaled loads, then play outputs).
    pub exponents: Vec<Vec<u8>>,
    /// Coefficients, `terms × dofs`, mapping monomials to standardised displacements.
    pub coef: Tensor,
    /// Root-mean-square residual of the fit per DOF over the training steps (m).
    pub train_rms_m: Vec<f64>,
    /// The ROM's inertia correction, when this map is fitted to the responses less it and
    /// adds it back ([`StaticPoly::fit_with_inertia`]); `None`: a map of the loads alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia: Option<Inertia>,
}

impl StaticPoly {
    /// Fits the map on every time step of `cases`.
    ///
    /// Fails on a bad configuration, an empty or inconsistent set of cases (differing DOFs
    /// or dt), or monomials that are collinear over the data with `ridge = 0`.
    pub fn fit(cases: &[Case], config: &PolyConfig) -> Result<Self, Error> {
        config.validate()?;
        let (dof_names, dt_s) = check_cases(cases)?;
        let loads: Vec<&Tensor> = cases.iter().map(|c| &c.loads).collect();
        let forcing = Scaling::fit(&loads);
        let output = Scaling::fit(&cases.iter().map(|c| &c.response).collect::<Vec<_>>());
        let play = match &config.play {
            Some(p) => {
                let scaled: Vec<Tensor> = loads.iter().map(|l| forcing.normalise(l)).collect();
                let rest = forcing.normalise(&Tensor::zeros(forcing.len(), 1));
                Some(PlayBank::from_config(
                    &scaled.iter().collect::<Vec<_>>(),
                    rest.data(),
                    &p.fractions,
                    p.directions,
                )?)
            }
            None => None,
        };
        let nl = forcing.len();
        let channels = nl + play.as_ref().map_or(0, PlayBank::operators);
        let tail = config.play.as_ref().map_or(0, |p| p.degree);
        let load_degree = config.play.as_ref().and_then(|p| p.load_degree);
        let exponents = play_terms(channels, config.degree, nl, tail, load_degree);
        let mut model = Self {
            config: config.clone(),
            dt_s,
            dof_names,
            forcing,
            play,
            output,
            exponents,
            coef: Tensor::zeros(0, 0),
            train_rms_m: Vec::new(),
            inertia: None,
        };
        let dofs = model.dof_names.len();
        let mut ls = Lstsq::new(model.exponents.len(), dofs);
        for c in cases {
            let phi = model.features(&c.loads);
            let y = model.output.normalise(&c.response);
            for k in 0..c.steps() {
                ls.push(phi.col(k), y.col(k));
            }
        }
        let rows = ls.rows();
        let sol = ls.solve(config.ridge * rows as f64)?;
        model.coef = sol.coef;
        model.train_rms_m = sol
            .residual
            .iter()
            .zip(&model.output.scale)
            .map(|(r, s)| (r / rows as f64).sqrt() * s)
            .collect();
        Ok(model)
    }

    /// Number of monomials.
    pub fn terms(&self) -> usize {
        self.exponents.len()
    }

    /// The monomials of the feature channels at every step (`terms × steps`).
    fn features(&self, loads: &Tensor) -> Tensor {
        let s = self.forcing.normalise(loads);
        let extra = self.play.as_ref().map(|b| b.transform(&s));
        let channels = s.rows() + extra.as_ref().map_or(0, Tensor::rows);
        let mut pows = vec![vec![0.0; self.config.degree + 1]; channels];
        let mut v = vec![0.0; channels];
        let mut phi = Tensor::zeros(self.terms(), loads.cols());
        for k in 0..loads.cols() {
            v[..s.rows()].copy_from_slice(s.col(k));
            if let Some(e) = &extra {
                v[s.rows()..].copy_from_slice(e.col(k));
            }
            eval_monomials(phi.col_mut(k), &self.exponents, &v, &mut pows);
        }
        phi
    }

    /// Displacements (`dofs × steps`, m) for loads (`4 × steps`, N and N·m), the shapes and
    /// units of [`crate::Rom::predict`]. With play inputs the operators start at rest.
    ///
    /// # Panics
    /// If `loads` has another number of channels than the training loads.
    pub fn predict(&self, loads: &Tensor) -> Tensor {
        assert_eq!(loads.rows(), self.forcing.len(), "load channels");
        let phi = self.features(loads);
        let mut y = Tensor::zeros(self.dof_names.len(), loads.cols());
        gemm(
            y.mat_mut(),
            faer::Accum::Replace,
            self.coef.mat().transpose(),
            phi.mat(),
        );
        let mut x = self.output.denormalise(&y);
        if let Some(i) = &self.inertia {
            let c = i.correction(loads, self.dt_s);
            for (v, d) in x.data_mut().iter_mut().zip(c.data()) {
                *v += d;
            }
        }
        x
    }

    /// The same map fitted to the responses less `inertia`'s correction, which its
    /// predictions add back: the static map with the ROM's own physics, so that the ROM's
    /// dynamics are judged against a baseline that has it too.
    ///
    /// # Errors
    /// As [`StaticPoly::fit`].
    pub fn fit_with_inertia(
        cases: &[Case],
        config: &PolyConfig,
        inertia: &Inertia,
    ) -> Result<Self, Error> {
        let qs: Vec<Case> = cases
            .iter()
            .map(|c| Case {
                response: inertia.remove(&c.response, &c.loads, c.dt),
                ..c.clone()
            })
            .collect();
        let mut m = Self::fit(&qs, config)?;
        m.inertia = Some(inertia.clone());
        Ok(m)
    }
}

impl Predictor for StaticPoly {
    fn label(&self) -> String {
        let degree = match self.config.degree {
            1 => "linear".to_string(),
            2 => "quadratic".to_string(),
            3 => "cubic".to_string(),
            d => format!("degree-{d}"),
        };
        let map = match &self.play {
            Some(b) if b.is_mixed() => format!(
                "static {degree} + {} play operators on {} load combinations",
                b.operators(),
                b.inputs()
            ),
            Some(b) => format!("static {degree} + {} play operators", b.operators()),
            None => format!("static {degree}"),
        };
        match self.inertia {
            Some(_) => format!("{map} + inertia"),
            None => map,
        }
    }

    fn predict(&self, loads: &Tensor) -> Result<Tensor, Error> {
        Ok(StaticPoly::predict(self, loads))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Responses `coef^T · monomials(s)` (`dofs × steps`) of a cubic in the standardised
    /// loads `s = (u − offset) / scale`.
    fn cubic_truth(coef: &Tensor, loads: &Tensor, sc: &Scaling) -> Tensor {
        let exps = monomials(4, 3, 4, 0);
        let s = sc.normalise(loads);
        let mut pows = vec![vec![0.0; 4]; 4];
        let mut phi = vec![0.0; exps.len()];
        let mut out = Tensor::zeros(coef.cols(), loads.cols());
        for k in 0..loads.cols() {
            eval_monomials(&mut phi, &exps, s.col(k), &mut pows);
            for j in 0..coef.cols() {
                out.set(j, k, (0..exps.len()).map(|t| coef.get(t, j) * phi[t]).sum());
            }
        }
        out
    }

    /// Random loads with SI-like magnitudes and offsets (so the scaling matters).
    fn random_loads(rng: &mut ChaCha8Rng, steps: usize) -> Tensor {
        let offset = [1e6, 0.0, -2e7, 1.5e8];
        let scale = [1e6, 5e5, 3e7, 2e8];
        Tensor::from_fn(4, steps, |c, _| {
            offset[c] + scale[c] * rng.random_range(-1.5f64..1.5)
        })
    }

    fn case(i: usize, loads: Tensor, response: Tensor) -> Case {
        Case {
            name: format!("case-{i}"),
            dt: 0.02,
            dof_names: (0..response.rows())
                .map(|j| format!("x{}", j + 1))
                .collect(),
            loads,
            response,
        }
    }

    #[test]
    fn monomial_counts_and_tail_degree() {
        // C(n + d, d) monomials of n variables up to degree d.
        assert_eq!(monomials(4, 3, 4, 0).len(), 35);
        assert_eq!(monomials(4, 2, 4, 0).len(), 15);
        assert_eq!(monomials(1, 3, 1, 0).len(), 4);
        // 4 loads + 8 plays, degree 3, plays at most linear: 35 + 8 · 15.
        let m = monomials(12, 3, 4, 1);
        assert_eq!(m.len(), 35 + 8 * 15);
        assert!(m
            .iter()
            .all(|e| e[4..].iter().map(|&x| x as usize).sum::<usize>() <= 1));
        assert!(m
            .iter()
            .all(|e| e.iter().map(|&x| x as usize).sum::<usize>() <= 3));
        let mut s = m.clone();
        s.sort();
        s.dedup();
        assert_eq!(s.len(), m.len(), "monomials are distinct");
    }

    #[test]
    fn recovers_the_coefficients_of_an_exact_cubic_map() {
        // Independent truth: responses generated by known coefficients of a cubic in the
        // loads standardised over the training data (the fit's own coordinates).
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let coef = Tensor::from_fn(35, 3, |_, _| rng.random_range(-1.0..1.0));
        let loads: Vec<Tensor> = (0..3).map(|_| random_loads(&mut rng, 700)).collect();
        let sc = Scaling::fit(&loads.iter().collect::<Vec<_>>());
        let cases: Vec<Case> = loads
            .into_iter()
            .enumerate()
            .map(|(i, l)| {
                let r = cubic_truth(&coef, &l, &sc);
                case(i, l, r)
            })
            .collect();
        let cfg = PolyConfig {
            ridge: 0.0,
            ..PolyConfig::default()
        };
        let m = StaticPoly::fit(&cases, &cfg).unwrap();
        assert_eq!((m.terms(), m.label().as_str()), (35, "static cubic"));
        // The fit acts on standardised outputs: undo that to compare with the truth.
        for t in 0..35 {
            for j in 0..3 {
                let got = m.coef.get(t, j) * m.output.scale[j]
                    + if t == 0 { m.output.offset[j] } else { 0.0 };
                assert!(
                    (got - coef.get(t, j)).abs() < 1e-10,
                    "term {t} dof {j}: {got} vs {}",
                    coef.get(t, j)
                );
            }
        }
        // Outputs are O(1–10): a residual of 1e-10 m RMS is rounding.
        assert!(
            m.train_rms_m.iter().all(|r| *r < 1e-10),
            "{:?}",
            m.train_rms_m
        );
    }

    #[test]
    fn reproduces_a_cubic_map_on_unseen_loads() {
        // The truth is a cubic in loads standardised by a fixed map unrelated to the data;
        // cubics are closed under affine changes of variable, so the fit must reproduce it
        // on loads it has not seen, to rounding, through save and reload.
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let coef = Tensor::from_fn(35, 5, |_, _| rng.random_range(-1.0..1.0));
        let fixed = Scaling {
            offset: vec![5e5, 1e5, 0.0, 1e8],
            scale: vec![2e6, 1e6, 5e7, 1e8],
        };
        let cases: Vec<Case> = (0..4)
            .map(|i| {
                let l = random_loads(&mut rng, 500);
                let r = cubic_truth(&coef, &l, &fixed);
                case(i, l, r)
            })
            .collect();
        let m = StaticPoly::fit(&cases, &PolyConfig::default()).unwrap();
        let json = serde_json::to_string(&m).unwrap();
        let m: StaticPoly = serde_json::from_str(&json).unwrap();
        let unseen = random_loads(&mut rng, 900);
        let want = cubic_truth(&coef, &unseen, &fixed);
        let got = m.predict(&unseen);
        let max = want.data().iter().fold(0.0f64, |a, b| a.max(b.abs()));
        for (a, b) in got.data().iter().zip(want.data()) {
            // 1e-9 of the largest output: rounding of a 35-term sum with the default ridge
            // (1e-10 · rows) biasing the well-determined coefficients by ~1e-10 relative.
            assert!((a - b).abs() < 1e-9 * max, "{a} vs {b} (max {max})");
        }
    }

    #[test]
    fn a_degree_below_the_truth_leaves_a_residual_and_play_adds_terms() {
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        let coef = Tensor::from_fn(35, 2, |_, _| rng.random_range(-1.0..1.0));
        let l = random_loads(&mut rng, 1200);
        let sc = Scaling::fit(&[&l]);
        let r = cubic_truth(&coef, &l, &sc);
        let cases = vec![case(0, l, r)];
        let lin = StaticPoly::fit(
            &cases,
            &PolyConfig {
                degree: 1,
                ..PolyConfig::default()
            },
        )
        .unwrap();
        assert_eq!((lin.terms(), lin.label().as_str()), (5, "static linear"));
        assert!(
            lin.train_rms_m.iter().all(|r| *r > 0.1),
            "{:?}",
            lin.train_rms_m
        );
        let hyst = StaticPoly::fit(
            &cases,
            &PolyConfig {
                play: Some(PlayConfig::default()),
                ..PolyConfig::default()
            },
        )
        .unwrap();
        // 4 loads × 8 thresholds = 32 plays entering linearly times loads up to degree 2.
        assert_eq!(hyst.terms(), 35 + 32 * 15);
        assert_eq!(hyst.label(), "static cubic + 32 play operators");
        assert_eq!(hyst.predict(&cases[0].loads).rows(), 2);
        // Plays on the 2 · 3 plane directions, entering alone: 35 + 6 · 8 terms.
        let mixed = StaticPoly::fit(
            &cases,
            &PolyConfig {
                play: Some(PlayConfig {
                    directions: 3,
                    load_degree: Some(0),
                    ..PlayConfig::default()
                }),
                ..PolyConfig::default()
            },
        )
        .unwrap();
        assert_eq!(mixed.terms(), 35 + 48);
        assert_eq!(
            mixed.label(),
            "static cubic + 48 play operators on 6 load combinations"
        );
    }

    #[test]
    fn play_terms_limit_the_loads_beside_a_play_output() {
        // Against a filter written out here: 3 loads and 2 plays, degree 3, plays linear.
        let all = monomials(5, 3, 3, 1);
        for limit in 0..=2 {
            let want: Vec<Vec<u8>> = all
                .iter()
                .filter(|e| {
                    let loads: u8 = e[..3].iter().sum();
                    let plays: u8 = e[3..].iter().sum();
                    plays == 0 || usize::from(loads) <= limit
                })
                .cloned()
                .collect();
            assert_eq!(play_terms(5, 3, 3, 1, Some(limit)), want, "limit {limit}");
        }
        assert_eq!(play_terms(5, 3, 3, 1, None), all);
        assert_eq!(play_terms(5, 3, 3, 1, Some(2)), all);
    }

    #[test]
    fn bad_config_and_cases_are_refused() {
        let bad = PolyConfig {
            ridge: -1.0,
            ..PolyConfig::default()
        };
        assert!(StaticPoly::fit(&[], &bad)
            .unwrap_err()
            .to_string()
            .contains("ridge"));
        let err = StaticPoly::fit(&[], &PolyConfig::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("no training cases"), "{err}");
    }
}
