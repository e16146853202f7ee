//! Read-only views of the vectors and matrices inside a model file, and the matrix–vector
//! kernels the runtime is built from.
//!
//! The views borrow the file's bytes in place (flash on a microcontroller): the writer aligns
//! every array to 4 bytes within the file and the loader requires the file itself to be 4-byte
//! aligned, so f32 arrays are plain `&[f32]` (via `bytemuck`, no `unsafe` here) that the compiler
//! reads with `VLDR`/`VLDM`. Lengths are checked once, when a view is made; afterwards every
//! access goes through iterators or `get`, which cannot index out of bounds (with the sizes
//! known at compile time, the optimiser removes the checks).
//!
//! Summation order is fixed: per row, four interleaved partial sums over the columns, combined
//! pairwise, then the leftover columns; Rust never contracts `a * b + c` into a fused
//! multiply-add, so host and target round identically.

use crate::error::Error;
use crate::format::{check_positive, f32s, Precision, WireMatrix};

/// Partial sums per row: independent chains for the host's SIMD lanes and the Cortex-M4F's FPU
/// pipeline, few enough that short rows (4 or 8 columns) are not all tail.
const LANES: usize = 4;
/// Rows computed together, so each input value is loaded once per block instead of once per
/// row; rows are independent, so the block size changes no bit. Cortex-M4F: 4 rows, whose 16
/// accumulators fit its 32 single-precision registers. Other targets (the x86-64 host, 16 SIMD
/// registers of 4 lanes, one per row): 4 rows for f32 weights, 8 for int8, whose longer
/// load-widen-convert chain per weight needs more independent rows in flight (measured with
/// `examples/step_time.rs`: int8 3.1 µs per step with 8 rows, 3.5 µs with 4; f32 1.51 µs with 4,
/// 1.57 µs with 8; 12 rows spill registers). Leftover rows go in a block of four (when the block
/// is larger), then one by one.
const BLOCK_F32: usize = 4;
#[cfg(target_arch = "arm")]
const BLOCK_INT8: usize = 4;
#[cfg(not(target_arch = "arm"))]
const BLOCK_INT8: usize = 8;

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
        // Only f32 and int8 files have `Matrix` weights (fixed point: `QMatrix`).
        match precision {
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
            _ => {
                if !wire.row_scales.data.is_empty() {
                    return Err(Error::BadLength {
                        field,
                        expected: 0,
                        found: wire.row_scales.data.len(),
                    });
                }
                Ok(Matrix::F32(f32s(field, wire.values.data, n)?))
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
            Matrix::F32(w) => {
                let part = Part {
                    w,
                    scales: &[],
                    cols,
                    col0,
                    x,
                };
                mul_acc_parts::<_, BLOCK_F32>(out, part, |v: &f32| *v);
            }
            Matrix::Int8 { q, scales } => {
                let part = Part {
                    w: q,
                    scales,
                    cols,
                    col0,
                    x,
                };
                mul_acc_parts::<_, BLOCK_INT8>(out, part, |v: &i8| f32::from(*v));
            }
        }
    }

    /// Entry `[r][k]` of a matrix with `cols` columns as the runtime uses it (int8:
    /// `scale[r] · q[r][k]`, one f32 product); 0 outside the matrix.
    #[inline(always)]
    pub fn get(&self, r: usize, k: usize, cols: usize) -> f32 {
        let i = r * cols + k;
        match *self {
            Matrix::F32(w) => w.get(i).copied().unwrap_or(0.0),
            Matrix::Int8 { q, scales } => {
                let s = scales.get(r).copied().unwrap_or(0.0);
                s * q.get(i).map_or(0.0, |&v| f32::from(v))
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

/// A matrix–vector product as the kernel sees it: columns `col0..col0 + x.len()` of a
/// `cols`-column matrix with weights of type `T` and row scales (empty for f32), times `x`.
struct Part<'m, 'x, T> {
    w: &'m [T],
    scales: &'m [f32],
    cols: usize,
    col0: usize,
    x: &'x [f32],
}

// Not derived: the derive would require `T: Copy`, and the fields are references.
impl<T> Clone for Part<'_, '_, T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for Part<'_, '_, T> {}

/// The shared kernel: rows in blocks of `B`, then (if `B > 4`) a block of four, then the
/// leftover rows one by one; each row's sum is `scale[r] · dot(row[col0..col0 + x.len()], x)` in
/// [`dot`]'s order, so blocking changes no bit. f32 matrices have no scales and use 1
/// (`1 · d = d` exactly).
#[inline(always)]
fn mul_acc_parts<T, const B: usize>(
    out: &mut [f32],
    p: Part<'_, '_, T>,
    get: impl Fn(&T) -> f32 + Copy,
) {
    let r0 = mul_acc_blocks::<T, B>(out, 0, p, get);
    let r0 = if B > 4 {
        mul_acc_blocks::<T, 4>(out, r0, p, get)
    } else {
        r0
    };
    for (r, o) in out.iter_mut().enumerate().skip(r0) {
        let s = p.scales.get(r).copied().unwrap_or(1.0);
        let row = p.w.get(r * p.cols..(r + 1) * p.cols).unwrap_or(&[]);
        *o += s * dot(seg(row, p.col0, p.x.len()), p.x, get);
    }
}

/// Rows `r0..` in whole blocks of `B`: `out[r] += scale[r] · dot(row r, x)`; returns the
/// first row not done.
#[inline(always)]
fn mul_acc_blocks<T, const B: usize>(
    out: &mut [f32],
    r0: usize,
    p: Part<'_, '_, T>,
    get: impl Fn(&T) -> f32 + Copy,
) -> usize {
    let mut r = r0;
    for ob in out.get_mut(r0..).unwrap_or(&mut []).chunks_exact_mut(B) {
        // f32 matrices have no scales: 1 for every row.
        let s: [f32; B] = p
            .scales
            .get(r..r + B)
            .and_then(|s| s.try_into().ok())
            .unwrap_or([1.0; B]);
        if let Some(wb) = p.w.get(r * p.cols..(r + B) * p.cols) {
            block_mul_acc(ob, wb, p.cols, p.col0, p.x, get, s);
        }
        r += B;
    }
    r
}

/// `out[b] += s[b] · dot(row b, x)` for the `B` rows of `wb` (`B · cols` weights).
#[inline(always)]
fn block_mul_acc<T, const B: usize>(
    ob: &mut [f32],
    wb: &[T],
    cols: usize,
    col0: usize,
    x: &[f32],
    get: impl Fn(&T) -> f32 + Copy,
    s: [f32; B],
) {
    // Row b's columns col0 + k lie at wb[b · cols + col0 + k]; every bound is a constant once
    // inlined, so the `get`s below compile to plain loads.
    let mut acc = [[0.0f32; LANES]; B];
    let mut xc = x.chunks_exact(LANES);
    for (j, xb) in (&mut xc).enumerate() {
        for (b, a) in acc.iter_mut().enumerate() {
            let k = b * cols + col0 + j * LANES;
            if let Some(wv) = wb.get(k..k + LANES) {
                lanes(a, wv, xb, get);
            }
        }
    }
    let xt = xc.remainder();
    let k_tail = col0 + (x.len() - xt.len());
    for (b, ((o, a), s)) in ob.iter_mut().zip(acc).zip(s).enumerate() {
        let k = b * cols + k_tail;
        let wt = wb.get(k..k + xt.len()).unwrap_or(&[]);
        let [l0, l1, l2, l3] = a;
        let d = ((l0 + l1) + (l2 + l3)) + sequential_dot(wt, xt, get);
        *o += s * d;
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

/// `Σ w[k] · x[k]` sequentially, from 0 in column order: the leftover columns after the
/// four-lane part, and the play mix's input.
#[inline(always)]
pub(crate) fn sequential_dot<T>(w: &[T], x: &[f32], get: impl Fn(&T) -> f32) -> f32 {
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
    let t = sequential_dot(wc.remainder(), xc.remainder(), get);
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
        // 15 rows × 13 columns of non-exact values, so every path runs: blocks of 8 (int8 off
        // ARM), of 4, and 3 single rows. The blocked kernel must reproduce `dot` row by row
        // exactly (same order of operations), times the row scale for int8.
        let (rows, cols) = (15, 13);
        let w: Vec<f32> = (0..rows * cols)
            .map(|i| ((i * 37 % 101) as f32 - 50.0) / 7.3)
            .collect();
        let q: Vec<i8> = (0..rows * cols)
            .map(|i| (i * 53 % 255) as i32 - 127)
            .map(|v| v as i8)
            .collect();
        let scales: Vec<f32> = (0..rows).map(|r| 0.01 + r as f32 / 97.0).collect();
        let x: Vec<f32> = (0..9).map(|i| (i as f32 + 0.1).sin()).collect();
        let mut out = vec![0.5f32; rows];
        f32_mul_acc(&w, cols, 3, &x, &mut out);
        let mut out_q = vec![0.5f32; rows];
        Matrix::Int8 {
            q: &q,
            scales: &scales,
        }
        .mul_acc(&mut out_q, cols, 3, &x);
        for r in 0..rows {
            let seg = r * cols + 3..r * cols + 12;
            let want = 0.5 + dot(&w[seg.clone()], &x, |v: &f32| *v);
            assert_eq!(out[r].to_bits(), want.to_bits(), "f32 row {r}");
            let want_q = 0.5 + scales[r] * dot(&q[seg], &x, |v: &i8| f32::from(*v));
            assert_eq!(out_q[r].to_bits(), want_q.to_bits(), "int8 row {r}");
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
}
