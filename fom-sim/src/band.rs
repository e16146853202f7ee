//! Symmetric banded matrices and their LDLᵀ factorisation.
//!
//! The pile's system matrices are symmetric with a half-bandwidth of 3 (one bending plane
//! per block, see [`crate::assembly`]) or 5 (x and y interleaved, for radially coupled
//! springs). For 124 unknowns a banded LDLᵀ costs about n·b² ≈ 1–3 kflop and allocates
//! nothing, which is far below the per-call overhead of a general sparse solver at this
//! size; it is exact for these matrices (no fill outside the band).

/// A symmetric `n × n` matrix with half-bandwidth `b`, stored as its lower band row by row:
/// entry `(i, j)`, `i − b ≤ j ≤ i`, sits at `data[i·(b+1) + (j + b − i)]` (the diagonal last).
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    n: usize,
    b: usize,
    data: Vec<f64>,
}

impl Band {
    /// A zero matrix.
    pub fn zeros(n: usize, b: usize) -> Self {
        Band {
            n,
            b,
            data: vec![0.0; n * (b + 1)],
        }
    }

    /// Order.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Half-bandwidth.
    pub fn bandwidth(&self) -> usize {
        self.b
    }

    /// Entry `(i, j)`; zero outside the band.
    ///
    /// # Panics
    /// If `i` or `j` is not below `n`.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        assert!(i < self.n);
        if i - j > self.b {
            0.0
        } else {
            self.data[i * (self.b + 1) + j + self.b - i]
        }
    }

    /// Adds `v` to entries `(i, j)` and `(j, i)` (once if `i == j`).
    ///
    /// # Panics
    /// If `(i, j)` lies outside the band or the matrix.
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        assert!(i < self.n && i - j <= self.b, "({i}, {j}) outside the band");
        self.data[i * (self.b + 1) + j + self.b - i] += v;
    }

    /// `self = a·x + c·y` entry by entry.
    ///
    /// # Panics
    /// If the shapes differ.
    pub fn set_combination(&mut self, a: f64, x: &Band, c: f64, y: &Band) {
        assert!(x.n == self.n && y.n == self.n && x.b == self.b && y.b == self.b);
        for ((s, xv), yv) in self.data.iter_mut().zip(&x.data).zip(&y.data) {
            *s = a * xv + c * yv;
        }
    }

    /// `self += a·x`.
    ///
    /// # Panics
    /// If the shapes differ.
    pub fn add_scaled(&mut self, a: f64, x: &Band) {
        assert!(x.n == self.n && x.b == self.b);
        for (s, xv) in self.data.iter_mut().zip(&x.data) {
            *s += a * xv;
        }
    }

    /// Copies the values of `x` (same shape).
    ///
    /// # Panics
    /// If the shapes differ.
    pub fn copy_from(&mut self, x: &Band) {
        assert!(x.n == self.n && x.b == self.b);
        self.data.copy_from_slice(&x.data);
    }

    /// `y = self · x`.
    ///
    /// # Panics
    /// If `x` or `y` is not of length `n`.
    pub fn mul(&self, y: &mut [f64], x: &[f64]) {
        assert!(x.len() == self.n && y.len() == self.n);
        let b = self.b;
        y.fill(0.0);
        for i in 0..self.n {
            let row = &self.data[i * (b + 1)..(i + 1) * (b + 1)];
            let j0 = i.saturating_sub(b);
            let mut acc = row[b] * x[i];
            let xi = x[i];
            for j in j0..i {
                let a = row[j + b - i];
                acc += a * x[j];
                y[j] += a * xi;
            }
            y[i] += acc;
        }
    }

    /// True when the order is even and no entry couples the two halves (the two bending
    /// planes of [`crate::assembly::Layout::Split`]).
    pub fn is_block_diagonal(&self) -> bool {
        let (n, b) = (self.n, self.b);
        if n % 2 == 1 || n < 2 * b {
            return false;
        }
        let h = n / 2;
        (h..h + b).all(|i| (i - b..h).all(|j| self.get(i, j) == 0.0))
    }

    /// `y = a·x + c·z` in one pass over both matrices (same shape).
    ///
    /// # Panics
    /// If the shapes or lengths differ.
    pub fn mul_sum(y: &mut [f64], a: &Band, x: &[f64], c: &Band, z: &[f64]) {
        let (n, b) = (a.n, a.b);
        assert!(c.n == n && c.b == b && x.len() == n && z.len() == n && y.len() == n);
        if b == 3 && n >= 4 {
            return Self::mul_sum3(y, a, x, c, z);
        }
        let w = b + 1;
        y.fill(0.0);
        for i in 0..n {
            let (ra, rc) = (&a.data[i * w..(i + 1) * w], &c.data[i * w..(i + 1) * w]);
            let (xi, zi) = (x[i], z[i]);
            let mut acc = ra[b] * xi + rc[b] * zi;
            for j in i.saturating_sub(b)..i {
                let (av, cv) = (ra[j + b - i], rc[j + b - i]);
                acc += av * x[j] + cv * z[j];
                y[j] += av * xi + cv * zi;
            }
            y[i] += acc;
        }
    }

    // Half-bandwidth 3: rows as fixed windows, so the inner loop has no bounds checks.
    fn mul_sum3(y: &mut [f64], a: &Band, x: &[f64], c: &Band, z: &[f64]) {
        y.fill(0.0);
        // The first three rows reach before column 0 only through zero slots.
        for i in 0..3 {
            for k in (3 - i)..4 {
                let j = i + k - 3;
                let (av, cv) = (a.data[4 * i + k], c.data[4 * i + k]);
                y[i] += av * x[j] + cv * z[j];
                if j != i {
                    y[j] += av * x[i] + cv * z[i];
                }
            }
        }
        for (i, (ra, rc)) in a
            .data
            .chunks_exact(4)
            .zip(c.data.chunks_exact(4))
            .enumerate()
            .skip(3)
        {
            let xw: &[f64; 4] = x[i - 3..=i].try_into().expect("window of 4");
            let zw: &[f64; 4] = z[i - 3..=i].try_into().expect("window of 4");
            let yw: &mut [f64; 4] = (&mut y[i - 3..=i]).try_into().expect("window of 4");
            let (xi, zi) = (xw[3], zw[3]);
            let mut acc = ra[3] * xi + rc[3] * zi;
            for k in 0..3 {
                acc += ra[k] * xw[k] + rc[k] * zw[k];
                yw[k] += ra[k] * xi + rc[k] * zi;
            }
            yw[3] += acc;
        }
    }

    /// Dense copy, row-major (for tests and small eigenproblems).
    pub fn to_dense(&self) -> Vec<f64> {
        let n = self.n;
        let mut d = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                d[i * n + j] = self.get(i, j);
            }
        }
        d
    }
}

/// The LDLᵀ factors of a [`Band`] (unit lower L in the band, D on the diagonal), with the
/// workspace to refactor without allocating.
#[derive(Debug, Clone)]
pub struct Ldlt {
    n: usize,
    b: usize,
    /// L below the diagonal in the same layout as [`Band`]; the diagonal slot holds 1/dᵢ.
    data: Vec<f64>,
    work: Vec<f64>,
    /// The factored matrix was block-diagonal with two equal halves.
    split: bool,
}

/// The factorisation met a pivot that is not positive: the matrix is not positive definite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NotPositiveDefinite {
    /// Row of the failing pivot.
    pub row: usize,
    /// The pivot value.
    pub pivot: f64,
}

impl Ldlt {
    /// Workspace for matrices of order `n` and half-bandwidth `b`.
    pub fn new(n: usize, b: usize) -> Self {
        Ldlt {
            n,
            b,
            data: vec![0.0; n * (b + 1)],
            work: vec![0.0; b + 1],
            split: false,
        }
    }

    /// Factors `a` (overwriting the previous factors). Only positive pivots are accepted:
    /// every matrix fom-sim factors is symmetric positive definite when the model is sound.
    ///
    /// # Panics
    /// If `a` has another shape than the workspace.
    pub fn factor(&mut self, a: &Band) -> Result<(), NotPositiveDefinite> {
        assert!(a.n == self.n && a.b == self.b);
        self.split = a.is_block_diagonal();
        match (self.split, self.b) {
            (true, 3) => self.factor_split3(a),
            (_, 3) => self.factor_b::<3>(a),
            (_, 5) => self.factor_b::<5>(a),
            _ => self.factor_dyn(a),
        }
    }

    // The two bandwidths fom-sim uses get loops of fixed length, which the compiler unrolls.
    fn factor_b<const B: usize>(&mut self, a: &Band) -> Result<(), NotPositiveDefinite> {
        let n = self.n;
        let w = B + 1;
        let l = &mut self.data;
        let mut t = [0.0f64; B];
        for i in 0..n {
            let arow = &a.data[i * w..(i + 1) * w];
            // t[k] = L[i][i-B+k] · d[i-B+k], built left to right.
            let k0 = B.saturating_sub(i);
            let mut dsum = 0.0;
            for k in k0..B {
                let j = i + k - B;
                let mut s = arow[k];
                // Σ over m < j in the band of both rows i and j.
                let jrow = &l[j * w..(j + 1) * w];
                for m in k0..k {
                    // Column i − B + m sits in row j = i − B + k at slot m + B − k.
                    s -= t[m] * jrow[m + B - k];
                }
                let inv_dj = jrow[B];
                t[k] = s;
                let lij = s * inv_dj;
                dsum += s * lij;
                l[i * w + k] = lij;
            }
            let d = arow[B] - dsum;
            if !(d > 0.0 && d.is_finite()) {
                return Err(NotPositiveDefinite { row: i, pivot: d });
            }
            l[i * w + B] = 1.0 / d;
        }
        Ok(())
    }

    fn factor_dyn(&mut self, a: &Band) -> Result<(), NotPositiveDefinite> {
        let (n, b) = (self.n, self.b);
        let w = b + 1;
        for i in 0..n {
            let k0 = b.saturating_sub(i);
            let mut dsum = 0.0;
            for k in k0..b {
                let j = i + k - b;
                let mut s = a.data[i * w + k];
                for m in k0..k {
                    s -= self.work[m] * self.data[j * w + m + b - k];
                }
                let inv_dj = self.data[j * w + b];
                self.work[k] = s;
                let lij = s * inv_dj;
                dsum += s * lij;
                self.data[i * w + k] = lij;
            }
            let d = a.data[i * w + b] - dsum;
            if !(d > 0.0 && d.is_finite()) {
                return Err(NotPositiveDefinite { row: i, pivot: d });
            }
            self.data[i * w + b] = 1.0 / d;
        }
        Ok(())
    }

    /// Solves `A x = r` in place (`x` holds `r` on entry).
    ///
    /// # Panics
    /// If `x` is not of length `n`.
    pub fn solve_in_place(&self, x: &mut [f64]) {
        assert_eq!(x.len(), self.n);
        match (self.split, self.b) {
            (true, 3) => self.solve_split3(x),
            _ => self.solve_dyn(x),
        }
    }

    fn solve_dyn(&self, x: &mut [f64]) {
        let (n, b) = (self.n, self.b);
        let w = b + 1;
        let l = &self.data;
        // L y = r
        for i in 0..n {
            let row = &l[i * w..(i + 1) * w];
            let mut s = x[i];
            for j in i.saturating_sub(b)..i {
                s -= row[j + b - i] * x[j];
            }
            x[i] = s;
        }
        // Lᵀ x = D⁻¹ y, gathering from the rows below.
        for i in (0..n).rev() {
            let mut s = x[i] * l[i * w + b];
            for k in i + 1..n.min(i + b + 1) {
                s -= l[k * w + i + b - k] * x[k];
            }
            x[i] = s;
        }
    }

    // Half-bandwidth 3, both halves of a block-diagonal matrix at once (the two bending
    // planes): two independent recurrences per loop iteration keep the floating-point units
    // busy where one alone would be latency-bound, and the last three rows of L and 1/d live
    // in registers. Rows before the first have L = 0, 1/d = 1 and their band slots in A are
    // zero, so the first rows need no special case.
    fn factor_split3(&mut self, a: &Band) -> Result<(), NotPositiveDefinite> {
        let h = self.n / 2;
        let (l0, l1) = self.data.split_at_mut(4 * h);
        let (a0, a1) = a.data.split_at(4 * h);
        // Per lane: rows i−3, i−2, i−1 of L (slots 0..3) and their 1/d.
        let mut prev = [[[0.0f64; 3]; 3]; 2];
        let mut inv = [[1.0f64; 3]; 2];
        for (i, (((ra0, ra1), rl0), rl1)) in a0
            .chunks_exact(4)
            .zip(a1.chunks_exact(4))
            .zip(l0.chunks_exact_mut(4))
            .zip(l1.chunks_exact_mut(4))
            .enumerate()
        {
            let mut d = [0.0f64; 2];
            for (lane, (ra, rl)) in [(ra0, &mut *rl0), (ra1, &mut *rl1)].into_iter().enumerate() {
                let p = &prev[lane];
                let q = &inv[lane];
                // Column i−3, i−2, i−1: s_k = a_k − Σ t_m L(j_k, col m).
                let t0 = ra[0];
                let t1 = ra[1] - t0 * p[1][2];
                let t2 = ra[2] - t0 * p[2][1] - t1 * p[2][2];
                let (c0, c1, c2) = (t0 * q[0], t1 * q[1], t2 * q[2]);
                d[lane] = ra[3] - t0 * c0 - t1 * c1 - t2 * c2;
                rl[0] = c0;
                rl[1] = c1;
                rl[2] = c2;
            }
            for (lane, (dv, rl)) in d.into_iter().zip([&mut *rl0, &mut *rl1]).enumerate() {
                if !(dv > 0.0 && dv.is_finite()) {
                    return Err(NotPositiveDefinite {
                        row: i + lane * h,
                        pivot: dv,
                    });
                }
                let r = 1.0 / dv;
                rl[3] = r;
                prev[lane] = [prev[lane][1], prev[lane][2], [rl[0], rl[1], rl[2]]];
                inv[lane] = [inv[lane][1], inv[lane][2], r];
            }
        }
        Ok(())
    }

    fn solve_split3(&self, x: &mut [f64]) {
        let h = self.n / 2;
        let (x0, x1) = x.split_at_mut(h);
        let (l0, l1) = self.data.split_at(4 * h);
        // L y = r with y_{i−3..i−1} in registers.
        let mut y = [[0.0f64; 3]; 2];
        for (((r0, r1), xa), xb) in l0
            .chunks_exact(4)
            .zip(l1.chunks_exact(4))
            .zip(x0.iter_mut())
            .zip(x1.iter_mut())
        {
            let s0 = *xa - r0[0] * y[0][0] - r0[1] * y[0][1] - r0[2] * y[0][2];
            let s1 = *xb - r1[0] * y[1][0] - r1[1] * y[1][1] - r1[2] * y[1][2];
            *xa = s0;
            *xb = s1;
            y = [[y[0][1], y[0][2], s0], [y[1][1], y[1][2], s1]];
        }
        // Lᵀ x = D⁻¹ y from the bottom: x_i = y_i/d_i − L(i+1,i) x_{i+1} − L(i+2,i) x_{i+2}
        // − L(i+3,i) x_{i+3}, with the three rows below and their x in registers.
        let mut below = [[[0.0f64; 3]; 3]; 2]; // rows i+1, i+2, i+3 (slots 0..3)
        let mut xs = [[0.0f64; 3]; 2]; // x_{i+1}, x_{i+2}, x_{i+3}
        for (((r0, r1), xa), xb) in l0
            .chunks_exact(4)
            .zip(l1.chunks_exact(4))
            .zip(x0.iter_mut())
            .zip(x1.iter_mut())
            .rev()
        {
            let (b, v) = (&below[0], &xs[0]);
            let s0 = *xa * r0[3] - b[0][2] * v[0] - b[1][1] * v[1] - b[2][0] * v[2];
            let (b, v) = (&below[1], &xs[1]);
            let s1 = *xb * r1[3] - b[0][2] * v[0] - b[1][1] * v[1] - b[2][0] * v[2];
            *xa = s0;
            *xb = s1;
            below = [
                [[r0[0], r0[1], r0[2]], below[0][0], below[0][1]],
                [[r1[0], r1[1], r1[2]], below[1][0], below[1][1]],
            ];
            xs = [[s0, xs[0][0], xs[0][1]], [s1, xs[1][0], xs[1][1]]];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn random_spd(n: usize, b: usize, seed: u64) -> Band {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut a = Band::zeros(n, b);
        for i in 0..n {
            for j in i.saturating_sub(b)..i {
                a.add(i, j, rng.random_range(-1.0..1.0));
            }
        }
        // Diagonal dominance makes it positive definite.
        for i in 0..n {
            a.add(i, i, 2.0 * b as f64 + rng.random_range(0.0..1.0));
        }
        a
    }

    #[test]
    fn solve_matches_the_matrix_product() {
        // Compared against the definition: A·x reproduces r to rounding (tolerance scales with
        // n·b·ε times the magnitudes, here O(1)).
        for &(n, b) in &[(1, 3), (7, 3), (40, 3), (40, 5), (25, 2), (30, 7)] {
            let a = random_spd(n, b, 7 + n as u64);
            let mut f = Ldlt::new(n, b);
            f.factor(&a).unwrap();
            let r: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let mut x = r.clone();
            f.solve_in_place(&mut x);
            let mut ax = vec![0.0; n];
            a.mul(&mut ax, &x);
            for i in 0..n {
                assert!((ax[i] - r[i]).abs() < 1e-12, "n={n} b={b} i={i}");
            }
        }
    }

    #[test]
    fn block_diagonal_matrices_take_the_two_lane_path_and_agree() {
        // Two independent random SPD halves: the split kernels must give the product back
        // (compared against A·x, as above), and so must the general kernel on the same data.
        let h = 31;
        let (a0, a1) = (random_spd(h, 3, 11), random_spd(h, 3, 12));
        let mut a = Band::zeros(2 * h, 3);
        for (off, part) in [(0, &a0), (h, &a1)] {
            for i in 0..h {
                for j in i.saturating_sub(3)..=i {
                    a.add(off + i, off + j, part.get(i, j));
                }
            }
        }
        assert!(a.is_block_diagonal());
        let mut f = Ldlt::new(2 * h, 3);
        f.factor(&a).unwrap();
        assert!(f.split);
        let r: Vec<f64> = (0..2 * h).map(|i| (i as f64 * 0.71).cos()).collect();
        let mut x = r.clone();
        f.solve_in_place(&mut x);
        let mut ax = vec![0.0; 2 * h];
        a.mul(&mut ax, &x);
        for i in 0..2 * h {
            assert!((ax[i] - r[i]).abs() < 1e-12, "i={i}");
        }
        let mut general = x.clone();
        general.copy_from_slice(&r);
        let mut g = Ldlt::new(2 * h, 3);
        g.factor_b::<3>(&a).unwrap();
        g.solve_dyn(&mut general);
        for i in 0..2 * h {
            assert!((general[i] - x[i]).abs() < 1e-13, "i={i}");
        }
    }

    #[test]
    fn indefinite_matrix_is_reported() {
        let mut a = Band::zeros(3, 3);
        a.add(0, 0, 1.0);
        a.add(1, 1, -1.0);
        a.add(2, 2, 1.0);
        let mut f = Ldlt::new(3, 3);
        assert_eq!(f.factor(&a).unwrap_err().row, 1);
    }

    #[test]
    fn mul_sum_matches_two_products() {
        let (a, c) = (random_spd(20, 3, 5), random_spd(20, 3, 6));
        let x: Vec<f64> = (0..20).map(|i| (i as f64).sin()).collect();
        let z: Vec<f64> = (0..20).map(|i| (i as f64).cos()).collect();
        let (mut ax, mut cz, mut s) = (vec![0.0; 20], vec![0.0; 20], vec![0.0; 20]);
        a.mul(&mut ax, &x);
        c.mul(&mut cz, &z);
        Band::mul_sum(&mut s, &a, &x, &c, &z);
        for i in 0..20 {
            assert!((s[i] - ax[i] - cz[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn mul_matches_dense_product() {
        let a = random_spd(12, 3, 3);
        let d = a.to_dense();
        let x: Vec<f64> = (0..12).map(|i| i as f64 - 5.5).collect();
        let mut y = vec![0.0; 12];
        a.mul(&mut y, &x);
        for i in 0..12 {
            let yd: f64 = (0..12).map(|j| d[i * 12 + j] * x[j]).sum();
            assert!((y[i] - yd).abs() < 1e-12);
        }
    }
}
