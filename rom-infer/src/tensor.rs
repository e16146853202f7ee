//! Read-only views of the vectors and matrices inside a model file, and the matrix–vector
//! kernels the runtime is built from.
//!
//! The views borrow the file's bytes in place (flash on a microcontroller): the writer aligns
//! every array to 4 bytes within the file and the loader requires the file itself to be 4-byte
//! aligned, so f32 arrays are plain `&[f32]` (via `bytemuck`, no `unsafe` here) that the compiler
//! reads with `VLDR`/`VLDM`. Lengths are checked once, when a view is made; afterwards every
//! access goes through iterators (`chunks_exact`, `zip`), which cannot index out of bounds.
//!
//! Summation order is fixed: per row, four interleaved partial sums over the columns, combined
//! pairwise, then the leftover columns; Rust never contracts `a * b + c` into a fused
//! multiply-add, so host and target round identically.

use crate::error::Error;
use crate::format::{Precision, WireMatrix};

/// Partial sums per row: independent chains for the host's SIMD lanes and the Cortex-M4F's FPU
/// pipeline, few enough that short rows (4 or 8 columns) are not all tail.
const LANES: usize = 4;
/// Rows computed together, so each input value is loaded once per block instead of once per
/// row (16 accumulators fit the Cortex-M4F's 32 single-precision registers).
const BLOCK: usize = 4;

/// A validated f32 array borrowed from a model file.
pub(crate) fn f32s<'a>(
    field: &'static str,
    bytes: &'a [u8],
    len: usize,
) -> Result<&'a [f32], Error> {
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
    let v: &[f32] = bytemuck::try_cast_slice(bytes).map_err(|_| Error::Misaligned { field })?;
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(Error::NonFinite { field, index }),
        None => Ok(v),
    }
}

/// Fails with [`Error::NonPositiveScale`] unless every entry is > 0.
pub(crate) fn check_positive(field: &'static str, v: &[f32]) -> Result<(), Error> {
    match v.iter().position(|&x| x <= 0.0) {
        Some(index) => Err(Error::NonPositiveScale { field, index }),
        None => Ok(()),
    }
}

/// A row-major `[out][in]` weight matrix borrowed from a model file, f32 or int8 with one f32
/// scale per row (`w[r][k] = scale[r] · q[r][k]`). The column count is not stored: the runtime
/// passes it from its const generics, so the kernels' loop bounds are compile-time constants.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Matrix<'a> {
    F32(&'a [f32]),
    Int8 { q: &'a [i8], scales: &'a [f32] },
}

impl<'a> Matrix<'a> {
    /// Checks length, alignment, finiteness and (int8) positive row scales.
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
                if !wire.row_scales.data.is_empty() {
                    return Err(Error::BadLength {
                        field,
                        expected: 0,
                        found: wire.row_scales.data.len(),
                    });
                }
                Ok(Matrix::F32(f32s(field, wire.values.data, n)?))
            }
            Precision::Int8 => {
                if wire.values.data.len() != n {
                    return Err(Error::BadLength {
                        field,
                        expected: n,
                        found: wire.values.data.len(),
                    });
                }
                let scales = f32s(field, wire.row_scales.data, rows)?;
                check_positive(field, scales)?;
                Ok(Matrix::Int8 {
                    q: bytemuck::cast_slice(wire.values.data),
                    scales,
                })
            }
        }
    }

    /// `out[r] += Σ_k w[r][col0 + k] · x[k]` for every row `r < out.len()` of a matrix with
    /// `cols` columns (callers guarantee `col0 + x.len() ≤ cols` and `out.len()` rows).
    /// For int8 the row's dot product of the raw `q` values is taken first and then multiplied
    /// by the row scale once.
    #[inline(always)]
    pub fn mul_acc(&self, out: &mut [f32], cols: usize, col0: usize, x: &[f32]) {
        match *self {
            Matrix::F32(w) => mul_acc_rows(out, w, cols, col0, x, |v: &f32| *v, &[]),
            Matrix::Int8 { q, scales } => {
                mul_acc_rows(out, q, cols, col0, x, |v: &i8| f32::from(*v), scales)
            }
        }
    }

    /// Every entry as the runtime uses it (int8: `scale[r] · q[r][k]`), row-major.
    #[cfg(any(test, feature = "std"))]
    pub fn dequantised(&self, cols: usize) -> std::vec::Vec<f32> {
        match *self {
            Matrix::F32(w) => w.to_vec(),
            Matrix::Int8 { q, scales } => q
                .chunks_exact(cols)
                .zip(scales)
                .flat_map(|(row, &s)| row.iter().map(move |&v| s * f32::from(v)))
                .collect(),
        }
    }
}

/// The shared kernel: rows in blocks of four, then the leftover rows one by one; each row's
/// sum is `scale[r] · dot(row[col0..col0 + x.len()], x)` in [`dot`]'s order, so blocking changes
/// no bit. f32 matrices have no scales and use 1 (`1 · d = d` exactly).
#[inline(always)]
fn mul_acc_rows<T>(
    out: &mut [f32],
    w: &[T],
    cols: usize,
    col0: usize,
    x: &[f32],
    get: impl Fn(&T) -> f32 + Copy,
    scales: &[f32],
) {
    let n = x.len();
    let mut scale = scales.iter().copied().chain(core::iter::repeat(1.0));
    let mut out_blocks = out.chunks_exact_mut(BLOCK);
    let mut w_blocks = w.chunks_exact(BLOCK * cols);
    for (ob, wb) in (&mut out_blocks).zip(&mut w_blocks) {
        let mut rows = wb.chunks_exact(cols).map(|r| seg(r, col0, n));
        let (Some(r0), Some(r1), Some(r2), Some(r3)) =
            (rows.next(), rows.next(), rows.next(), rows.next())
        else {
            continue;
        };
        let mut acc = [[0.0f32; LANES]; BLOCK];
        let [a0, a1, a2, a3] = &mut acc;
        let (mut c0, mut c1, mut c2, mut c3) = (
            r0.chunks_exact(LANES),
            r1.chunks_exact(LANES),
            r2.chunks_exact(LANES),
            r3.chunks_exact(LANES),
        );
        let mut xc = x.chunks_exact(LANES);
        for ((((xb, w0), w1), w2), w3) in (&mut xc)
            .zip(&mut c0)
            .zip(&mut c1)
            .zip(&mut c2)
            .zip(&mut c3)
        {
            lanes(a0, w0, xb, get);
            lanes(a1, w1, xb, get);
            lanes(a2, w2, xb, get);
            lanes(a3, w3, xb, get);
        }
        let xt = xc.remainder();
        let tails = [
            tail(c0.remainder(), xt, get),
            tail(c1.remainder(), xt, get),
            tail(c2.remainder(), xt, get),
            tail(c3.remainder(), xt, get),
        ];
        for ((o, a), t) in ob.iter_mut().zip(acc).zip(tails) {
            let [l0, l1, l2, l3] = a;
            let d = ((l0 + l1) + (l2 + l3)) + t;
            *o += scale.next().unwrap_or(1.0) * d;
        }
    }
    let rest = w_blocks.remainder().chunks_exact(cols);
    for (o, r) in out_blocks.into_remainder().iter_mut().zip(rest) {
        *o += scale.next().unwrap_or(1.0) * dot(seg(r, col0, n), x, get);
    }
}

/// Columns `col0..col0 + n` of a row (empty if out of range, which validated sizes rule out).
#[inline(always)]
fn seg<T>(row: &[T], col0: usize, n: usize) -> &[T] {
    row.get(col0..col0 + n).unwrap_or(&[])
}

/// `acc[l] += w[l] · x[l]` for the four lanes. The chunks come from `chunks_exact(LANES)`;
/// as arrays their length is a compile-time constant, which lets the host compiler turn the four
/// lanes into one SIMD multiply and add.
#[inline(always)]
fn lanes<T>(acc: &mut [f32; LANES], w: &[T], x: &[f32], get: impl Fn(&T) -> f32) {
    if let (Ok(w), Ok(x)) = (<&[T; LANES]>::try_from(w), <&[f32; LANES]>::try_from(x)) {
        for ((a, wv), xv) in acc.iter_mut().zip(w).zip(x) {
            *a += get(wv) * *xv;
        }
    }
}

/// `Σ w[k] · x[k]` sequentially: the leftover columns after the four-lane part.
#[inline(always)]
fn tail<T>(w: &[T], x: &[f32], get: impl Fn(&T) -> f32) -> f32 {
    let mut t = 0.0f32;
    for (wv, xv) in w.iter().zip(x) {
        t += get(wv) * *xv;
    }
    t
}

/// `Σ w[k] · x[k]` over `min(w.len(), x.len())` terms in the kernel's order.
#[inline(always)]
fn dot<T>(w: &[T], x: &[f32], get: impl Fn(&T) -> f32 + Copy) -> f32 {
    let mut acc = [0.0f32; LANES];
    let mut wc = w.chunks_exact(LANES);
    let mut xc = x.chunks_exact(LANES);
    for (wb, xb) in (&mut wc).zip(&mut xc) {
        lanes(&mut acc, wb, xb, get);
    }
    let t = tail(wc.remainder(), xc.remainder(), get);
    let [a0, a1, a2, a3] = acc;
    ((a0 + a1) + (a2 + a3)) + t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs `mul_acc` on an f32 `rows × cols` matrix given as values.
    fn f32_mul_acc(w: &[f32], cols: usize, col0: usize, x: &[f32], out: &mut [f32]) {
        Matrix::F32(w).mul_acc(out, cols, col0, x);
    }

    #[test]
    fn dot_products_match_closed_forms_on_exact_values() {
        // Small integers: every partial sum is exact in f32, so any summation order must give
        // the closed form Σ_{k=1..n} k·(k+1), for f32 and int8 weights and every tail length.
        for n in 0..13usize {
            let w: Vec<f32> = (1..=n).map(|k| k as f32).collect();
            let q: Vec<i8> = (1..=n).map(|k| k as i8).collect();
            let x: Vec<f32> = (1..=n).map(|k| (k + 1) as f32).collect();
            let expected: f32 = (1..=n).map(|k| (k * (k + 1)) as f32).sum();
            assert_eq!(dot(&w, &x, |v: &f32| *v), expected, "n = {n}");
            assert_eq!(dot(&q, &x, |v: &i8| f32::from(*v)), expected, "n = {n}");
        }
    }

    #[test]
    fn blocked_rows_equal_single_row_dots_bit_for_bit() {
        // 11 rows (two blocks of 4 + 3 leftover) × 13 columns of non-exact values: the blocked
        // kernel must reproduce `dot` row by row exactly (same order of operations).
        let (rows, cols) = (11, 13);
        let w: Vec<f32> = (0..rows * cols)
            .map(|i| ((i * 37 % 101) as f32 - 50.0) / 7.3)
            .collect();
        let x: Vec<f32> = (0..9).map(|i| (i as f32 + 0.1).sin()).collect();
        let mut out = vec![0.5f32; rows];
        f32_mul_acc(&w, cols, 3, &x, &mut out);
        for (r, o) in out.iter().enumerate() {
            let row = &w[r * cols + 3..r * cols + 12];
            assert_eq!(
                o.to_bits(),
                (0.5 + dot(row, &x, |v: &f32| *v)).to_bits(),
                "row {r}"
            );
        }
    }

    #[test]
    fn mul_acc_uses_the_column_offset_and_row_scales() {
        // 2 × 3 matrix [[1, 2, 3], [4, 5, 6]], x = [10, 100] applied at column offset 1:
        // out = [1 + 2·10 + 3·100, 1 + 5·10 + 6·100].
        let mut out = [1.0f32; 2];
        f32_mul_acc(
            &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            3,
            1,
            &[10.0, 100.0],
            &mut out,
        );
        assert_eq!(out, [321.0, 651.0]);
        // int8 with row scales 0.5 and 2 and a negative entry.
        let m = Matrix::Int8 {
            q: &[1, 2, 3, 4, -5, 6],
            scales: &[0.5, 2.0],
        };
        let mut out = [0.0f32; 2];
        m.mul_acc(&mut out, 3, 1, &[10.0, 100.0]);
        assert_eq!(out, [0.5 * 320.0, 2.0 * 550.0]);
    }

    #[test]
    fn misaligned_or_short_arrays_are_rejected() {
        let buf = [0u32; 3];
        let bytes: &[u8] = bytemuck::cast_slice(&buf);
        assert!(f32s("v", &bytes[..8], 2).is_ok());
        assert_eq!(
            f32s("v", &bytes[1..9], 2),
            Err(Error::Misaligned { field: "v" })
        );
        assert_eq!(
            f32s("v", &bytes[..7], 2),
            Err(Error::BadLength {
                field: "v",
                expected: 8,
                found: 7
            })
        );
    }
}
