//! Gauss–Legendre quadrature, used to integrate wave kinematics over the water depth, drag
//! over the tower height and coherence over the rotor disc.

/// Gauss–Legendre nodes and weights on `[-1, 1]`.
#[derive(Debug, Clone)]
pub struct GaussLegendre {
    /// `(node, weight)` pairs.
    pub points: Vec<(f64, f64)>,
}

impl GaussLegendre {
    /// The `n`-point rule (exact for polynomials of degree `2n − 1`), nodes found by Newton's
    /// method on the Legendre polynomial from the Chebyshev-like initial guesses.
    ///
    /// # Panics
    /// If `n == 0`.
    pub fn new(n: usize) -> Self {
        assert!(n > 0, "at least one quadrature point");
        let mut points = Vec::with_capacity(n);
        for i in 0..n {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (p, d) = legendre(n, x);
                dp = d;
                let step = p / d;
                x -= step;
                if step.abs() < 1e-15 {
                    break;
                }
            }
            let (_, d) = legendre(n, x);
            if d != 0.0 {
                dp = d;
            }
            points.push((x, 2.0 / ((1.0 - x * x) * dp * dp)));
        }
        points.reverse();
        GaussLegendre { points }
    }

    /// The rule mapped to `[a, b]`: `(node, weight)` pairs.
    pub fn on(&self, a: f64, b: f64) -> impl Iterator<Item = (f64, f64)> + '_ {
        let (m, h) = (0.5 * (a + b), 0.5 * (b - a));
        self.points.iter().map(move |&(x, w)| (m + h * x, h * w))
    }
}

/// `P_n(x)` and `P_n'(x)` by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
        p0 = p1;
        p1 = p2;
    }
    let d = n as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_polynomials_of_degree_2n_minus_1_exactly() {
        // Closed form: ∫_a^b x^m dx = (b^{m+1} − a^{m+1})/(m+1).
        let (a, b) = (-30.0_f64, 0.0_f64);
        for n in [1usize, 4, 12, 20] {
            let gl = GaussLegendre::new(n);
            for m in 0..(2 * n) as i32 {
                let got: f64 = gl.on(a, b).map(|(x, w)| w * x.powi(m)).sum();
                let want = (b.powi(m + 1) - a.powi(m + 1)) / (m + 1) as f64;
                let scale = 30f64.powi(m + 1);
                assert!(
                    (got - want).abs() < 1e-12 * scale,
                    "n {n} m {m}: {got} {want}"
                );
            }
        }
    }
}
