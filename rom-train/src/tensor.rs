//! Column-major `f64` storage for weights, gradients and batched activations.
//!
//! Every layer keeps its parameters in a [`Tensor`]: a flat, serialisable buffer that
//! [`faer`] views as a matrix for the matrix products, and that the optimiser walks as one
//! slice. Batched activations use the same type with one sample per column, so a sample's
//! features are contiguous and a batch is a plain `features × batch` matrix.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use serde::{Deserialize, Serialize};

/// A dense column-major matrix of `f64`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tensor {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

impl Tensor {
    /// A `rows × cols` matrix of zeros.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Self {
            rows,
            cols,
            data: vec![0.0; rows * cols],
        }
    }

    /// A `rows × cols` matrix with entry `(i, j) = f(i, j)`.
    pub fn from_fn(rows: usize, cols: usize, mut f: impl FnMut(usize, usize) -> f64) -> Self {
        let mut data = Vec::with_capacity(rows * cols);
        for j in 0..cols {
            for i in 0..rows {
                data.push(f(i, j));
            }
        }
        Self { rows, cols, data }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// The column-major buffer.
    pub fn data(&self) -> &[f64] {
        &self.data
    }

    /// The column-major buffer, mutable.
    pub fn data_mut(&mut self) -> &mut [f64] {
        &mut self.data
    }

    /// Entry `(i, j)`.
    ///
    /// # Panics
    /// If `i >= rows` or `j >= cols`.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        assert!(i < self.rows && j < self.cols, "index out of bounds");
        self.data[j * self.rows + i]
    }

    /// Sets entry `(i, j)`.
    ///
    /// # Panics
    /// If `i >= rows` or `j >= cols`.
    pub fn set(&mut self, i: usize, j: usize, value: f64) {
        assert!(i < self.rows && j < self.cols, "index out of bounds");
        self.data[j * self.rows + i] = value;
    }

    /// Column `j` as a slice.
    pub fn col(&self, j: usize) -> &[f64] {
        &self.data[j * self.rows..(j + 1) * self.rows]
    }

    /// Column `j` as a mutable slice.
    pub fn col_mut(&mut self, j: usize) -> &mut [f64] {
        &mut self.data[j * self.rows..(j + 1) * self.rows]
    }

    /// Columns `start..end` as a contiguous slice.
    pub fn cols_slice(&self, start: usize, end: usize) -> &[f64] {
        &self.data[start * self.rows..end * self.rows]
    }

    /// Columns `start..end` as a contiguous mutable slice.
    pub fn cols_slice_mut(&mut self, start: usize, end: usize) -> &mut [f64] {
        &mut self.data[start * self.rows..end * self.rows]
    }

    /// A faer view of the whole matrix.
    pub fn mat(&self) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(&self.data, self.rows, self.cols)
    }

    /// A mutable faer view of the whole matrix.
    pub fn mat_mut(&mut self) -> MatMut<'_, f64> {
        MatMut::from_column_major_slice_mut(&mut self.data, self.rows, self.cols)
    }

    /// A faer view of columns `start..end`.
    pub fn cols_mat(&self, start: usize, end: usize) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(self.cols_slice(start, end), self.rows, end - start)
    }

    /// A mutable faer view of columns `start..end`.
    pub fn cols_mat_mut(&mut self, start: usize, end: usize) -> MatMut<'_, f64> {
        let rows = self.rows;
        MatMut::from_column_major_slice_mut(self.cols_slice_mut(start, end), rows, end - start)
    }

    /// Sets every entry to zero.
    pub fn fill_zero(&mut self) {
        self.data.iter_mut().for_each(|x| *x = 0.0);
    }

    /// Row-major copy (`[row][col]` flattened), the layout of the model file.
    pub fn to_row_major(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.data.len());
        for i in 0..self.rows {
            for j in 0..self.cols {
                out.push(self.data[j * self.rows + i]);
            }
        }
        out
    }

    /// True if every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.data.iter().all(|x| x.is_finite())
    }
}

/// A view of a contiguous column-major slice as a `rows × (len / rows)` matrix.
pub fn view(data: &[f64], rows: usize) -> MatRef<'_, f64> {
    MatRef::from_column_major_slice(data, rows, data.len() / rows.max(1))
}

/// `dst = lhs · rhs` (`Accum::Replace`) or `dst += lhs · rhs` (`Accum::Add`), sequential.
///
/// Training runs on a small shared machine, so parallelism is explicit and off here.
///
/// # Panics
/// If the shapes do not agree.
pub fn gemm(dst: MatMut<'_, f64>, accum: Accum, lhs: MatRef<'_, f64>, rhs: MatRef<'_, f64>) {
    matmul(dst, accum, lhs, rhs, 1.0, Par::Seq);
}

/// Adds `bias[i]` to row `i` of every column of the `rows × n` column-major buffer `data`.
pub fn add_bias(data: &mut [f64], bias: &[f64]) {
    for col in data.chunks_exact_mut(bias.len()) {
        for (x, b) in col.iter_mut().zip(bias) {
            *x += b;
        }
    }
}

/// Adds the row sums of the `rows × n` column-major buffer `data` into `acc` (length `rows`).
pub fn add_row_sums(acc: &mut [f64], data: &[f64]) {
    for col in data.chunks_exact(acc.len()) {
        for (a, x) in acc.iter_mut().zip(col) {
            *a += x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gemm_matches_hand_product() {
        // Compared against a hand-computed 2×2 product.
        let a = Tensor::from_fn(2, 3, |i, j| (i * 3 + j) as f64);
        let b = Tensor::from_fn(3, 2, |i, j| (i + 2 * j) as f64 - 1.0);
        let mut c = Tensor::zeros(2, 2);
        gemm(c.mat_mut(), Accum::Replace, a.mat(), b.mat());
        for i in 0..2 {
            for j in 0..2 {
                let expect: f64 = (0..3).map(|k| a.get(i, k) * b.get(k, j)).sum();
                assert_eq!(c.get(i, j), expect);
            }
        }
        assert_eq!(a.to_row_major(), vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
    }
}
