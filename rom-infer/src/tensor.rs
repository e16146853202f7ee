//! Read-only views of the vectors and matrices inside a model file, and the dot products the
//! runtime is built from.
//!
//! The views borrow little-endian bytes straight from the file (flash on a microcontroller) and
//! decode each value with `from_le_bytes` as it is used, so no weight is copied to RAM and no
//! alignment is needed. Lengths are checked once, when the view is made; afterwards every access
//! goes through iterators (`chunks_exact`, `zip`), which cannot index out of bounds.
//!
//! Summation order is fixed (four interleaved partial sums, combined pairwise, then the tail),
//! and Rust never contracts `a * b + c` into a fused multiply-add, so host and target round
//! identically.

use crate::error::Error;
use crate::format::{Precision, WireMatrix};

/// Partial sums per dot product: enough independent chains for the host's pipelines and the
/// Cortex-M4F's FPU, few enough that short rows (4 or 8 entries) are not all tail.
const LANES: usize = 4;

/// Decodes one little-endian f32 from a chunk that `chunks_exact(4)` guarantees has 4 bytes.
#[inline(always)]
fn le_f32(b: &[u8]) -> f32 {
    <[u8; 4]>::try_from(b).map_or(0.0, f32::from_le_bytes)
}

/// A vector of `len` little-endian f32 values borrowed from a model file.
#[derive(Debug, Clone, Copy)]
pub(crate) struct F32Slice<'a> {
    bytes: &'a [u8],
}

impl<'a> F32Slice<'a> {
    /// A view of `bytes` as exactly `len` f32 values.
    pub fn new(field: &'static str, bytes: &'a [u8], len: usize) -> Result<Self, Error> {
        let expected = len
            .checked_mul(4)
            .ok_or(Error::InvalidDimension { field, value: len })?;
        if bytes.len() != expected {
            return Err(Error::BadLength {
                field,
                expected,
                found: bytes.len(),
            });
        }
        Ok(F32Slice { bytes })
    }

    /// The values in order.
    #[inline(always)]
    pub fn iter(&self) -> impl Iterator<Item = f32> + 'a {
        self.bytes.chunks_exact(4).map(le_f32)
    }

    pub fn check_finite(&self, field: &'static str) -> Result<(), Error> {
        match self.iter().position(|v| !v.is_finite()) {
            Some(index) => Err(Error::NonFinite { field, index }),
            None => Ok(()),
        }
    }

    pub fn check_positive(&self, field: &'static str) -> Result<(), Error> {
        match self.iter().position(|v| v <= 0.0) {
            Some(index) => Err(Error::NonPositiveScale { field, index }),
            None => Ok(()),
        }
    }
}

/// A `rows × cols` row-major weight matrix borrowed from a model file, f32 or int8 with one f32
/// scale per row.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Matrix<'a> {
    F32 {
        values: &'a [u8],
        cols: usize,
    },
    Int8 {
        values: &'a [u8],
        scales: F32Slice<'a>,
        cols: usize,
    },
}

impl<'a> Matrix<'a> {
    /// Checks lengths, finiteness and (int8) positive row scales.
    pub fn new(
        field: &'static str,
        precision: Precision,
        wire: WireMatrix<'a>,
        rows: usize,
        cols: usize,
    ) -> Result<Self, Error> {
        let n = rows
            .checked_mul(cols)
            .ok_or(Error::InvalidDimension { field, value: rows })?;
        match precision {
            Precision::F32 => {
                let values = F32Slice::new(field, wire.values, n)?;
                values.check_finite(field)?;
                if !wire.row_scales.is_empty() {
                    return Err(Error::BadLength {
                        field,
                        expected: 0,
                        found: wire.row_scales.len(),
                    });
                }
                Ok(Matrix::F32 {
                    values: wire.values,
                    cols,
                })
            }
            Precision::Int8 => {
                if wire.values.len() != n {
                    return Err(Error::BadLength {
                        field,
                        expected: n,
                        found: wire.values.len(),
                    });
                }
                let scales = F32Slice::new(field, wire.row_scales, rows)?;
                scales.check_finite(field)?;
                scales.check_positive(field)?;
                Ok(Matrix::Int8 {
                    values: wire.values,
                    scales,
                    cols,
                })
            }
        }
    }

    /// `out[r] += Σ_k w[r][col0 + k] · x[k]` for every row `r` (as many rows as `out` has, as
    /// many `k` as `x` has; both are within the matrix by construction of the callers).
    /// For int8 the row's dot product of the raw `q` values is taken first and then multiplied
    /// by the row scale once.
    #[inline(always)]
    pub fn mul_acc(&self, out: &mut [f32], col0: usize, x: &[f32]) {
        match *self {
            Matrix::F32 { values, cols } => {
                for (o, row) in out.iter_mut().zip(values.chunks_exact(cols * 4)) {
                    let seg = row.get(col0 * 4..).unwrap_or(&[]);
                    *o += dot_f32(seg, x);
                }
            }
            Matrix::Int8 {
                values,
                scales,
                cols,
            } => {
                for ((o, row), s) in out
                    .iter_mut()
                    .zip(values.chunks_exact(cols))
                    .zip(scales.iter())
                {
                    let seg = row.get(col0..).unwrap_or(&[]);
                    *o += s * dot_i8(seg, x);
                }
            }
        }
    }

    /// Entry `[r][c]` as the runtime uses it (int8: `scale[r] · q[r][c]`), for decoding a
    /// file back into a host-side spec.
    #[cfg(any(test, feature = "std"))]
    pub fn dequantised(&self) -> std::vec::Vec<f32> {
        match *self {
            Matrix::F32 { values, .. } => values.chunks_exact(4).map(le_f32).collect(),
            Matrix::Int8 {
                values,
                scales,
                cols,
            } => values
                .chunks_exact(cols)
                .zip(scales.iter())
                .flat_map(|(row, s)| row.iter().map(move |&q| s * f32::from(q as i8)))
                .collect(),
        }
    }
}

/// `Σ w[k] · x[k]` over `min(w.len() / 4, x.len())` terms, `w` little-endian f32 bytes.
#[inline(always)]
fn dot_f32(w: &[u8], x: &[f32]) -> f32 {
    let mut acc = [0.0f32; LANES];
    let mut wc = w.chunks_exact(4 * LANES);
    let mut xc = x.chunks_exact(LANES);
    for (wb, xb) in (&mut wc).zip(&mut xc) {
        for ((a, wq), &xv) in acc.iter_mut().zip(wb.chunks_exact(4)).zip(xb) {
            *a += le_f32(wq) * xv;
        }
    }
    let mut tail = 0.0f32;
    for (wq, &xv) in wc.remainder().chunks_exact(4).zip(xc.remainder()) {
        tail += le_f32(wq) * xv;
    }
    let [a0, a1, a2, a3] = acc;
    ((a0 + a1) + (a2 + a3)) + tail
}

/// `Σ q[k] · x[k]` with `q` as i8 bytes, same order as [`dot_f32`].
#[inline(always)]
fn dot_i8(q: &[u8], x: &[f32]) -> f32 {
    let mut acc = [0.0f32; LANES];
    let mut qc = q.chunks_exact(LANES);
    let mut xc = x.chunks_exact(LANES);
    for (qb, xb) in (&mut qc).zip(&mut xc) {
        for ((a, &qv), &xv) in acc.iter_mut().zip(qb).zip(xb) {
            *a += f32::from(qv as i8) * xv;
        }
    }
    let mut tail = 0.0f32;
    for (&qv, &xv) in qc.remainder().iter().zip(xc.remainder()) {
        tail += f32::from(qv as i8) * xv;
    }
    let [a0, a1, a2, a3] = acc;
    ((a0 + a1) + (a2 + a3)) + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    fn le(v: &[f32]) -> Vec<u8> {
        v.iter().flat_map(|x| x.to_le_bytes()).collect()
    }

    #[test]
    fn dot_products_match_a_plain_sum_on_exact_values() {
        // Small integers: every partial sum is exact in f32, so any summation order must give
        // the closed-form value Σ k·(k+1) for k = 1..=n.
        for n in 0..13usize {
            let w: Vec<f32> = (1..=n).map(|k| k as f32).collect();
            let x: Vec<f32> = (1..=n).map(|k| (k + 1) as f32).collect();
            let expected: f32 = (1..=n).map(|k| (k * (k + 1)) as f32).sum();
            assert_eq!(dot_f32(&le(&w), &x), expected, "n = {n}");
            let q: Vec<u8> = (1..=n).map(|k| (k as i8).to_le_bytes()[0]).collect();
            assert_eq!(dot_i8(&q, &x), expected, "n = {n}");
        }
    }

    #[test]
    fn int8_reads_negative_bytes_as_negative() {
        let q = [(-127i8) as u8, 127, (-1i8) as u8];
        assert_eq!(dot_i8(&q, &[1.0, 1.0, 1.0]), -1.0);
    }

    #[test]
    fn mul_acc_uses_the_column_offset_and_row_scales() {
        // 2 × 3 matrix [[1, 2, 3], [4, 5, 6]], x = [10, 100] applied at column offset 1:
        // out = [2·10 + 3·100, 5·10 + 6·100] plus the initial [1, 1].
        let values = le(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let m = Matrix::new(
            "m",
            Precision::F32,
            WireMatrix {
                values: &values,
                row_scales: &[],
            },
            2,
            3,
        )
        .unwrap();
        let mut out = [1.0f32; 2];
        m.mul_acc(&mut out, 1, &[10.0, 100.0]);
        assert_eq!(out, [321.0, 651.0]);

        let q = [1u8, 2, 3, 4, 5, 6];
        let scales = le(&[0.5, 2.0]);
        let m = Matrix::new(
            "m",
            Precision::Int8,
            WireMatrix {
                values: &q,
                row_scales: &scales,
            },
            2,
            3,
        )
        .unwrap();
        let mut out = [0.0f32; 2];
        m.mul_acc(&mut out, 1, &[10.0, 100.0]);
        assert_eq!(out, [0.5 * 320.0, 2.0 * 650.0]);
    }
}
