//! Linear least squares `min ‖X β − Y‖² + λ ‖β‖²` for tall problems, by a QR factorisation
//! accumulated block of rows by block of rows, so the regressor matrix (hundreds of thousands
//! of rows) is never held in memory at once and the normal equations' squared condition number
//! is never formed.
//!
//! The accumulator keeps the upper-triangular factor `T` of the augmented matrix `[X | Y]`
//! (`(p + m) × (p + m)`). Appending rows `[X_b | Y_b]` refactors `[T ; X_b Y_b]`, which has the
//! same Gram matrix as all rows so far, hence the same triangular factor up to row signs.
//! At the end `T = [[R, C], [0, S]]` with `R β = C` the least-squares solution and the column
//! norms of `S` the residual norms per output. The ridge `λ` enters as `p` extra rows
//! `[√λ I | 0]`, which is exactly Tikhonov regularisation.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::qr::no_pivoting::factor::{qr_in_place, qr_in_place_scratch};
use faer::linalg::triangular_solve::solve_upper_triangular_in_place;
use faer::{Mat, Par};

use crate::error::Error;
use crate::tensor::Tensor;

/// Rows appended per factorisation: large enough that the QR works on blocks, small enough
/// that the block (`ROWS × (p + m)`) stays in cache-friendly megabytes.
const ROWS: usize = 2048;

/// A least-squares problem being accumulated (see the module docs).
#[derive(Clone, Debug)]
pub struct Lstsq {
    p: usize,
    m: usize,
    /// Triangular factor of the rows so far, `(p + m) × (p + m)`.
    t: Mat<f64>,
    /// Rows waiting to be folded into `t` (`ROWS × (p + m)`, the first `pending` used).
    buf: Mat<f64>,
    pending: usize,
    rows: usize,
}

/// A solved least-squares problem.
#[derive(Clone, Debug)]
pub struct Solution {
    /// Coefficients, `p × m` (column `j` fits output `j`).
    pub coef: Tensor,
    /// Residual sum of squares `‖X β − y_j‖²` per output over the data rows (the ridge's
    /// penalty not included).
    pub residual: Vec<f64>,
    /// Number of data rows.
    pub rows: usize,
}

impl Lstsq {
    /// An empty problem with `p` regressors and `m` outputs.
    pub fn new(p: usize, m: usize) -> Self {
        let n = p + m;
        Self {
            p,
            m,
            t: Mat::zeros(n, n),
            buf: Mat::zeros(ROWS, n),
            pending: 0,
            rows: 0,
        }
    }

    /// Number of data rows pushed so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Appends one data row: regressors `x` (length `p`) and outputs `y` (length `m`).
    ///
    /// # Panics
    /// If the lengths differ from `p` and `m`.
    pub fn push(&mut self, x: &[f64], y: &[f64]) {
        assert!(x.len() == self.p && y.len() == self.m, "row length");
        let r = self.pending;
        for (j, v) in x.iter().chain(y).enumerate() {
            self.buf[(r, j)] = *v;
        }
        self.pending += 1;
        self.rows += 1;
        if self.pending == ROWS {
            self.fold();
        }
    }

    /// Folds the pending rows into the triangular factor.
    fn fold(&mut self) {
        if self.pending == 0 {
            return;
        }
        let n = self.p + self.m;
        let rows = n + self.pending;
        let mut a = Mat::<f64>::zeros(rows, n);
        a.as_mut().get_mut(..n, ..).copy_from(self.t.as_ref());
        a.as_mut()
            .get_mut(n.., ..)
            .copy_from(self.buf.as_ref().get(..self.pending, ..));
        self.t = triangular_factor(a);
        self.pending = 0;
    }

    /// Solves with ridge `lambda ≥ 0` (absolute, in the regressors' units squared).
    ///
    /// Fails if a regressor is (numerically) a combination of the others and `lambda` is zero:
    /// the pivot `|R_ii|` falls below `1e-13 · max_j |R_jj|`, so the coefficients would be
    /// rounding noise. The message names the regressor by its index.
    pub fn solve(mut self, lambda: f64) -> Result<Solution, Error> {
        self.fold();
        let (p, m) = (self.p, self.m);
        let n = p + m;
        if self.rows == 0 {
            return Err(Error::Data("least squares with no data rows".into()));
        }
        let data = self.t;
        let t = if lambda > 0.0 {
            let mut a = Mat::<f64>::zeros(n + p, n);
            a.as_mut().get_mut(..n, ..).copy_from(data.as_ref());
            for i in 0..p {
                a[(n + i, i)] = lambda.sqrt();
            }
            triangular_factor(a)
        } else {
            data.clone()
        };
        let rmax = (0..p).map(|i| t[(i, i)].abs()).fold(0.0, f64::max);
        // A NaN pivot counts as failed too.
        let tiny = |v: f64| v.is_nan() || v.abs() <= 1e-13 * rmax;
        if let Some(i) = (0..p).find(|&i| tiny(t[(i, i)])) {
            return Err(Error::Data(format!(
                "least squares: regressor {i} of {p} is a linear combination of the others \
                 over the data (pivot {:.3e}, largest {rmax:.3e}); use a positive ridge",
                t[(i, i)]
            )));
        }
        let mut c = t.as_ref().get(..p, p..).to_owned();
        solve_upper_triangular_in_place(t.as_ref().get(..p, ..p), c.as_mut(), Par::Seq);
        // ‖X β − y‖² = ‖[R_d C_d; 0 S_d] [β; −1]‖² with the data's own factor.
        let residual = (0..m)
            .map(|j| {
                (0..n)
                    .map(|i| {
                        let fit: f64 = (i..p).map(|k| data[(i, k)] * c[(k, j)]).sum();
                        (fit - data[(i, p + j)]).powi(2)
                    })
                    .sum()
            })
            .collect();
        Ok(Solution {
            coef: Tensor::from_fn(p, m, |i, j| c[(i, j)]),
            residual,
            rows: self.rows,
        })
    }
}

/// The upper-triangular `n × n` factor `R` of the QR factorisation of `a` (`rows ≥ n`).
fn triangular_factor(mut a: Mat<f64>) -> Mat<f64> {
    let (rows, n) = a.shape();
    debug_assert!(rows >= n);
    let block = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(rows, n);
    let mut coeff = Mat::<f64>::zeros(block, n);
    let mut mem = MemBuffer::new(qr_in_place_scratch::<f64>(
        rows,
        n,
        block,
        Par::Seq,
        Default::default(),
    ));
    qr_in_place(
        a.as_mut(),
        coeff.as_mut(),
        Par::Seq,
        MemStack::new(&mut mem),
        Default::default(),
    );
    Mat::from_fn(n, n, |i, j| if i <= j { a[(i, j)] } else { 0.0 })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Solves the normal equations by Gaussian elimination: an independent second
    /// implementation, accurate here because the test problem is well conditioned.
    fn normal_equations(x: &[Vec<f64>], y: &[Vec<f64>], lambda: f64) -> Vec<Vec<f64>> {
        let (p, m) = (x[0].len(), y[0].len());
        let mut a = vec![vec![0.0; p + m]; p];
        for (xr, yr) in x.iter().zip(y) {
            for i in 0..p {
                for j in 0..p {
                    a[i][j] += xr[i] * xr[j];
                }
                for j in 0..m {
                    a[i][p + j] += xr[i] * yr[j];
                }
            }
        }
        for (i, row) in a.iter_mut().enumerate() {
            row[i] += lambda;
        }
        for k in 0..p {
            let piv = a[k][k];
            for i in 0..p {
                if i != k {
                    let f = a[i][k] / piv;
                    let pivot_row = a[k].clone();
                    for (x, y) in a[i].iter_mut().zip(&pivot_row) {
                        *x -= f * y;
                    }
                }
            }
        }
        (0..p)
            .map(|i| (0..m).map(|j| a[i][p + j] / a[i][i]).collect())
            .collect()
    }

    #[test]
    fn matches_normal_equations_and_residual() {
        // 5000 rows (more than two blocks) of 6 regressors and 3 outputs with noise.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (p, m, n) = (6, 3, 5000);
        let x: Vec<Vec<f64>> = (0..n)
            .map(|_| (0..p).map(|_| rng.random_range(-1.0..1.0)).collect())
            .collect();
        let y: Vec<Vec<f64>> = x
            .iter()
            .map(|r| {
                (0..m)
                    .map(|j| {
                        r.iter()
                            .enumerate()
                            .map(|(i, v)| v * (i + j) as f64)
                            .sum::<f64>()
                            + 0.1 * rng.random_range(-1.0..1.0)
                    })
                    .collect()
            })
            .collect();
        for lambda in [0.0, 50.0] {
            let mut ls = Lstsq::new(p, m);
            for (xr, yr) in x.iter().zip(&y) {
                ls.push(xr, yr);
            }
            let sol = ls.solve(lambda).unwrap();
            let want = normal_equations(&x, &y, lambda);
            for (i, wi) in want.iter().enumerate() {
                for (j, w) in wi.iter().enumerate() {
                    let got = sol.coef.get(i, j);
                    assert!(
                        (got - w).abs() < 1e-10,
                        "λ {lambda} β[{i},{j}] {got} vs {w}"
                    );
                }
            }
            // The residual from the factor against the residual computed directly.
            for j in 0..m {
                let direct: f64 = x
                    .iter()
                    .zip(&y)
                    .map(|(xr, yr)| {
                        let f: f64 = (0..p).map(|i| xr[i] * sol.coef.get(i, j)).sum();
                        (yr[j] - f).powi(2)
                    })
                    .sum();
                assert!((sol.residual[j] - direct).abs() < 1e-9 * direct);
            }
        }
    }

    #[test]
    fn collinear_regressors_need_a_ridge() {
        let mut ls = Lstsq::new(2, 1);
        for k in 0..100 {
            let v = k as f64;
            ls.push(&[v, 2.0 * v], &[v]);
        }
        let err = ls.clone().solve(0.0).unwrap_err().to_string();
        assert!(err.contains("regressor 1 of 2"), "{err}");
        // With a ridge the minimum-norm-like solution β = (1, 2)/5 · 1 is approached.
        let sol = ls.solve(1e-6).unwrap();
        assert!((sol.coef.get(0, 0) - 0.2).abs() < 1e-6);
        assert!((sol.coef.get(1, 0) - 0.4).abs() < 1e-6);
    }
}
