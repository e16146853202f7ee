//! The PISA soil reaction model for monopiles: four reaction components, each a conic
//! backbone in normalised form.
//!
//! - distributed lateral load p(v) (N/m), the translational node springs;
//! - distributed moment m(ψ) (N·m/m) from the vertical shear tractions on the pile wall,
//!   rotational springs at the nodes;
//! - base shear H(v) (N) and base moment M(ψ) (N·m) at the toe.
//!
//! Each component is the conic function of Byrne et al. (2020, eq. 2; Burd et al. 2020):
//! with X = x̄/x̄u and Y = ȳ/ȳu,
//!
//! ```text
//! (1 − n) (Y − κX) (Y − 1) − n (Y − X)² = 0   for X < 1,   Y = 1 beyond;   κ = k̄ x̄u / ȳu,
//! ```
//!
//! whose initial slope is k̄, which reaches ȳu at x̄u with zero slope, and whose curvature n
//! runs from bilinear (n = 0) to an ever more gradual transition as n → 1. A curve whose initial stiffness
//! is below the secant to the ultimate point (κ ≤ 1) is the straight line to it, as in
//! openpile.
//!
//! The normalisations (Byrne et al. 2020 table 1, Burd et al. 2020 table 1), with D the
//! diameter:
//!
//! | component | sand: x̄ | sand: ȳ | clay: x̄ | clay: ȳ |
//! |---|---|---|---|---|
//! | p(v) | v G0 / (σ'v D) | p / (σ'v D) | v G0 / (su D) | p / (su D) |
//! | m(ψ) | ψ G0 / σ'v | m / (\|p\| D) | ψ G0 / su | m / (su D²) |
//! | H(v) | v G0 / (σ'v D) | H / (σ'v D²) | v G0 / (su D) | H / (su D²) |
//! | M(ψ) | ψ G0 / σ'v | M / (σ'v D³) | ψ G0 / su | M / (su D³) |
//!
//! The sand's distributed moment scales with the lateral load |p| at the same depth: the
//! shear traction on the wall is friction on the normal stress the lateral load mobilises.
//! The base springs use σ'v, su and G0 at the toe.
//!
//! The rule-based parameter sets are [`dunkirk_sand`] (the General Dunkirk Sand Model,
//! Burd et al. 2020 table 6, with D_R as a fraction) and [`cowden_clay`] (Byrne et al. 2020
//! table 5): distributed parameters vary with z/D (and z/L for sand), base parameters with
//! L/D. The values were read from openpile 1.0.3 (`openpile/utils/{py,mt,Hb,Mb}_curves.py`),
//! which transcribes those tables.

/// A conic backbone in normalised form: the four PISA parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conic {
    /// Normalised displacement (rotation) x̄u at which the ultimate reaction is reached.
    pub x_u: f64,
    /// Normalised initial stiffness k̄.
    pub k: f64,
    /// Curvature n in [0, 1).
    pub n: f64,
    /// Normalised ultimate reaction ȳu.
    pub y_u: f64,
}

impl Conic {
    /// Normalised reaction and its derivative at the normalised displacement `x` ≥ 0.
    ///
    /// The value is the root of the quadratic in Y that starts at the origin, written as
    /// 2c / (−b + √(b² − 4ac)) (no cancellation near the origin); the derivative follows
    /// from the implicit equation, dY/dX = −F_X / F_Y.
    pub fn eval(&self, x: f64) -> (f64, f64) {
        let Conic { x_u, k, n, y_u } = *self;
        if !(y_u > 0.0 && x_u > 0.0) {
            return (0.0, 0.0);
        }
        let xn = x / x_u;
        if xn >= 1.0 {
            return (y_u, 0.0);
        }
        let kappa = k * x_u / y_u;
        if kappa <= 1.0 {
            return (y_u * xn, y_u / x_u);
        }
        let a = 1.0 - 2.0 * n;
        let b = 2.0 * n * xn - (1.0 - n) * (1.0 + kappa * xn);
        let c = (1.0 - n) * kappa * xn - n * xn * xn;
        let disc = (b * b - 4.0 * a * c).max(0.0);
        let den = -b + disc.sqrt();
        let yn = if den != 0.0 { 2.0 * c / den } else { 1.0 };
        let yn = yn.clamp(0.0, 1.0);
        let fx = 2.0 * n * (yn - xn) - (1.0 - n) * kappa * (yn - 1.0);
        let fy = -2.0 * n * (yn - xn) + (1.0 - n) * (2.0 * yn - kappa * xn - 1.0);
        let slope = if fy != 0.0 { (-fx / fy).max(0.0) } else { 0.0 };
        (y_u * yn, y_u / x_u * slope)
    }

    /// The implicit conic F(X, Y) (zero on the curve), for tests.
    pub fn residual(&self, x: f64, y: f64) -> f64 {
        let Conic { x_u, k, n, y_u } = *self;
        let (xn, yn, kappa) = (x / x_u, y / y_u, k * x_u / y_u);
        (1.0 - n) * (yn - kappa * xn) * (yn - 1.0) - n * (yn - xn).powi(2)
    }
}

/// A conic in physical units: x = x̄ · `x_scale` (m or rad), y = ȳ · `y_scale` (N, N·m, or a
/// multiplier of the lateral force for the sand's distributed moment).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaledConic {
    /// The normalised curve.
    pub curve: Conic,
    /// Physical displacement (rotation) per normalised unit.
    pub x_scale: f64,
    /// Physical reaction per normalised unit, the node's tributary length included.
    pub y_scale: f64,
}

impl ScaledConic {
    /// Reaction and tangent at `a` ≥ 0; zero when either scale is zero (a mudline node in
    /// sand, where σ'v = 0).
    pub fn eval(&self, a: f64) -> (f64, f64) {
        if !(self.x_scale > 0.0 && self.y_scale > 0.0) {
            return (0.0, 0.0);
        }
        let (y, k) = self.curve.eval(a / self.x_scale);
        (y * self.y_scale, k * self.y_scale / self.x_scale)
    }
}

/// The distributed components at one depth: lateral load and moment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Distributed {
    /// p(v).
    pub lateral: Conic,
    /// m(ψ).
    pub moment: Conic,
}

/// The base components: shear and moment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Base {
    /// H(v).
    pub shear: Conic,
    /// M(ψ).
    pub moment: Conic,
}

/// The General Dunkirk Sand Model (Burd et al. 2020, table 6) at depth ratio `z_d` = z/D
/// and `z_l` = z/L, relative density `dr` as a fraction.
pub fn dunkirk_sand(dr: f64, z_d: f64, z_l: f64) -> Distributed {
    let m_u = 0.2605 + (-0.1989 + 0.2019 * dr) * z_l;
    // The distributed moment is bilinear: n = 0, x̄u = m̄u / k̄.
    let k_m = 17.0;
    Distributed {
        lateral: Conic {
            x_u: 146.1 - 92.11 * dr,
            k: 8.731 - 0.6982 * dr - 0.9178 * z_d,
            n: 0.917 + 0.06193 * dr,
            y_u: 0.3667 + 25.89 * dr + (0.3375 - 8.9 * dr) * z_l,
        },
        moment: Conic {
            x_u: m_u / k_m,
            k: k_m,
            n: 0.0,
            y_u: m_u,
        },
    }
}

/// The General Dunkirk Sand Model's base components (Burd et al. 2020, table 6) for the
/// slenderness `l_d` = L/D.
pub fn dunkirk_sand_base(dr: f64, l_d: f64) -> Base {
    Base {
        shear: Conic {
            x_u: 0.5150 + 2.883 * dr + (0.1695 - 0.7018 * dr) * l_d,
            k: 6.505 - 2.985 * dr + (-0.007969 - 0.4299 * dr) * l_d,
            n: 0.09978 + 0.7974 * dr + (0.004994 - 0.07005 * dr) * l_d,
            y_u: 0.09952 + 0.7996 * dr + (0.03988 - 0.1606 * dr) * l_d,
        },
        moment: Conic {
            x_u: 44.89,
            k: 0.3515,
            n: 0.3 + 0.4986 * dr,
            y_u: 0.09981 + 0.3710 * dr + (0.01998 - 0.09041 * dr) * l_d,
        },
    }
}

/// The Cowden clay model (Byrne et al. 2020, table 5) at depth ratio `z_d` = z/D.
pub fn cowden_clay(z_d: f64) -> Distributed {
    let (k_m, m_u) = (1.420 - 0.09643 * z_d, 0.2899 - 0.04775 * z_d);
    Distributed {
        lateral: Conic {
            x_u: 241.4,
            k: 10.6 - 1.650 * z_d,
            n: 0.9390 - 0.03345 * z_d,
            y_u: 10.7 - 7.101 * (-0.3085 * z_d).exp(),
        },
        // Bilinear like the sand's: n = 0, x̄u = m̄u / k̄.
        moment: Conic {
            x_u: m_u / k_m,
            k: k_m,
            n: 0.0,
            y_u: m_u,
        },
    }
}

/// The Cowden clay model's base components (Byrne et al. 2020, table 5) for `l_d` = L/D.
pub fn cowden_clay_base(l_d: f64) -> Base {
    Base {
        shear: Conic {
            x_u: 235.7,
            k: 2.717 - 0.3575 * l_d,
            n: 0.8793 - 0.03150 * l_d,
            y_u: 0.4038 + 0.04812 * l_d,
        },
        moment: Conic {
            x_u: 173.1,
            k: 0.2146 - 0.002132 * l_d,
            n: 1.079 - 0.1087 * l_d,
            y_u: 0.8192 - 0.08588 * l_d,
        },
    }
}

/// Why a conic's parameters cannot make a reaction curve, if they cannot: the parameter's
/// name and the requirement.
pub fn conic_defect(c: &Conic) -> Option<(&'static str, f64, &'static str)> {
    if !(c.x_u > 0.0 && c.x_u.is_finite()) {
        Some(("x_u", c.x_u, "must be positive"))
    } else if !(c.k > 0.0 && c.k.is_finite()) {
        Some(("k", c.k, "must be positive"))
    } else if !(c.n >= 0.0 && c.n < 1.0) {
        Some(("n", c.n, "must lie in [0, 1)"))
    } else if !(c.y_u >= 0.0 && c.y_u.is_finite()) {
        Some(("y_u", c.y_u, "must not be negative"))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn curves() -> Vec<Conic> {
        let mut v = Vec::new();
        for z_d in [0.0, 0.5, 1.5, 3.0] {
            for dr in [0.45, 0.75, 1.0] {
                let d = dunkirk_sand(dr, z_d, z_d / 3.2);
                v.extend([d.lateral, d.moment]);
                let b = dunkirk_sand_base(dr, 3.2);
                v.extend([b.shear, b.moment]);
            }
            let c = cowden_clay(z_d);
            v.extend([c.lateral, c.moment]);
        }
        let b = cowden_clay_base(3.2);
        v.extend([b.shear, b.moment]);
        // A conic of curvature one half (a = 0 in the quadratic) and one below the secant.
        v.push(Conic {
            x_u: 10.0,
            k: 3.0,
            n: 0.5,
            y_u: 2.0,
        });
        v.push(Conic {
            x_u: 10.0,
            k: 0.1,
            n: 0.7,
            y_u: 2.0,
        });
        v
    }

    #[test]
    fn conic_solves_its_equation_and_meets_its_corners() {
        for c in curves() {
            assert_eq!(c.eval(0.0).0, 0.0);
            let kappa = c.k * c.x_u / c.y_u;
            let k0 = if kappa > 1.0 { c.k } else { c.y_u / c.x_u };
            assert!((c.eval(0.0).1 - k0).abs() < 1e-12 * k0, "{c:?}");
            assert_eq!(c.eval(c.x_u), (c.y_u, 0.0));
            assert_eq!(c.eval(2.0 * c.x_u), (c.y_u, 0.0));
            if kappa > 1.0 {
                for i in 1..100 {
                    let x = c.x_u * i as f64 / 100.0;
                    let y = c.eval(x).0;
                    assert!(c.residual(x, y).abs() < 1e-12, "{c:?} {x} {y}");
                }
            }
        }
    }

    #[test]
    fn conic_matches_openpile_points() {
        // openpile 1.0.3 `openpile.core.misc.conic(x_u, n, k, y_u, 15)` (float32), GDSM p-y
        // at D_R = 0.75, z/D = 1, z/L = 0.3 and Cowden p-y at z/D = 1, sampled by
        // peers/openpile/conic_points.py.
        let sand = dunkirk_sand(0.75, 1.0, 0.3).lateral;
        let clay = cowden_clay(1.0).lateral;
        for (c, points) in [(sand, SAND_POINTS), (clay, CLAY_POINTS)] {
            for [x, y] in points {
                let v = c.eval(x).0;
                assert!((v - y).abs() <= 2e-6 * c.y_u, "{x}: {v} against {y}");
            }
        }
    }

    /// See `conic_matches_openpile_points`.
    const SAND_POINTS: [[f64; 2]; 4] = [
        [0.077_017_503_658_134_95, 0.372_322_291_135_787_96],
        [1.540_349_965_570_494_4, 2.595_340_013_504_028_3],
        [27.726_299_285_888_672, 12.600_620_269_775_39],
        [84.719_25, 17.882_949_829_101_562],
    ];
    const CLAY_POINTS: [[f64; 2]; 4] = [
        [0.241_400_011_465_884_75, 0.814_968_824_386_596_7],
        [4.827_999_892_085_791, 3.198_234_558_105_468_8],
        [86.903_999_328_613_28, 5.343_107_223_510_742],
        [265.54, 5.483_974_933_624_268],
    ];

    #[test]
    fn parameter_sets_match_the_published_tables() {
        // Burd et al. 2020 table 6 at D_R = 0.75 (z/D = 0): p-y x̄u = 146.1 − 92.11·0.75,
        // k̄ = 8.731 − 0.6982·0.75; Byrne et al. 2020 table 5 at z/D = 0: p̄u = 10.7 − 7.101.
        let s = dunkirk_sand(0.75, 0.0, 0.0);
        assert!((s.lateral.x_u - 77.0175).abs() < 1e-12);
        assert!((s.lateral.k - 8.20735).abs() < 1e-12);
        assert!((s.moment.x_u * s.moment.k - s.moment.y_u).abs() < 1e-15);
        let c = cowden_clay(0.0);
        assert!((c.lateral.y_u - 3.599).abs() < 1e-12);
        assert_eq!(c.lateral.x_u, 241.4);
        let b = cowden_clay_base(3.0);
        assert!((b.moment.n - (1.079 - 3.0 * 0.1087)).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn conics_are_monotone_with_exact_tangents(idx in 0usize..64, f in 0.0f64..1.2) {
            let all = curves();
            let c = all[idx % all.len()];
            let x = f * c.x_u;
            let (y, k) = c.eval(x);
            prop_assert!(k >= 0.0 && y >= 0.0 && y <= c.y_u);
            let h = 1e-7 * c.x_u;
            prop_assert!(c.eval(x + h).0 >= y);
            // Kinks: the ultimate point of a bilinear or straight curve, the corner of a
            // bilinear one at x̄u.
            let kappa = c.k * c.x_u / c.y_u;
            let corner = if c.n == 0.0 || kappa <= 1.0 { c.y_u / c.k.max(c.y_u / c.x_u) } else { c.x_u };
            prop_assume!((x - corner).abs() > 4.0 * h && (x - c.x_u).abs() > 4.0 * h && x > 2.0 * h);
            let fd = (c.eval(x + h).0 - c.eval(x - h).0) / (2.0 * h);
            prop_assert!((fd - k).abs() <= 1e-5 * c.k.max(c.y_u / c.x_u), "x={} fd={} k={}", x, fd, k);
        }
    }
}
