//! The integer matrix–vector kernel: i16 or i8 weights times i16 activations into i32
//! accumulators.
//!
//! Every product of an i16 (or i8) weight and an i16 activation is at most 2³⁰ in magnitude, so
//! it is exact in i32; the sum is done with wrapping adds, and the loader has proven that no
//! partial sum can leave the i32 range (`Σ_k |q[r][k]| · 2¹⁵ + |b[r]| ≤ 2³¹ − 1`, FORMAT.md),
//! so it never wraps and is the exact integer dot product, in any order, on any target.
//!
//! Written for the Cortex-M4's DSP extension: a plain multiply-accumulate loop over i16
//! weights and inputs, which LLVM's ARM backend turns into `SMLAD` (two multiply-accumulates,
//! one 32-bit load of each operand pair) when the loop keeps a run-time trip count. With the
//! const-generic sizes inlined it would unroll the loop completely and emit one `SMLABB` per
//! weight instead (measured), so the kernels are `#[inline(never)]` and take the sizes at run
//! time (inlining the short products of the forcing and latent columns instead, fully unrolled,
//! measured 98 000 instead of 67 000 instructions per step). `firmware/check.sh` fails if the
//! step's code has no `SMLAD`. i8 weights get `LDRSB` + `SMLABB`, one instruction per
//! multiply-accumulate more.

/// A row-major `[out][in]` integer weight matrix borrowed from a model file. The row exponents
/// (`w[r][k] = q[r][k] · 2^e[r]`) are kept beside it by the caller; the column count is passed
/// from the runtime's const generics, as for the f32 kernels.
#[derive(Debug, Clone, Copy)]
pub(crate) enum QMatrix<'a> {
    /// 16-bit weights.
    I16(&'a [i16]),
    /// 8-bit weights.
    I8(&'a [i8]),
}

impl QMatrix<'_> {
    /// `acc[r] += Σ_k q[r][col0 + k] · x[k]` for every row `r < acc.len()` of a matrix with
    /// `cols` columns (callers guarantee `col0 + x.len() ≤ cols`).
    #[inline(always)]
    pub fn mul_acc(&self, acc: &mut [i32], cols: usize, col0: usize, x: &[i16]) {
        match *self {
            QMatrix::I16(q) => rows_i16(acc, q, cols, col0, x),
            QMatrix::I8(q) => rows_i8(acc, q, cols, col0, x),
        }
    }

    /// `mul_acc` for an input split in two adjacent column ranges: `xa` from column `col0`,
    /// `xb` right after it. Two four-column parts (the forcing and the latent of a model
    /// without play operators) become one eight-column product per row.
    #[inline(always)]
    pub fn mul_acc2(&self, acc: &mut [i32], cols: usize, col0: usize, xa: &[i16], xb: &[i16]) {
        match *self {
            QMatrix::I16(q) => rows2_i16(acc, q, cols, col0, xa, xb),
            QMatrix::I8(q) => rows2_i8(acc, q, cols, col0, xa, xb),
        }
    }

    /// Weight `q[r][k]` widened, for the host decoder and the load-time bound.
    pub fn get(&self, index: usize) -> Option<i32> {
        match *self {
            QMatrix::I16(q) => q.get(index).map(|&v| i32::from(v)),
            QMatrix::I8(q) => q.get(index).map(|&v| i32::from(v)),
        }
    }

    /// Number of weights.
    pub fn len(&self) -> usize {
        match *self {
            QMatrix::I16(q) => q.len(),
            QMatrix::I8(q) => q.len(),
        }
    }
}

#[inline(never)]
fn rows_i16(acc: &mut [i32], q: &[i16], cols: usize, col0: usize, x: &[i16]) {
    rows::<_, false>(acc, q, cols, col0, x, |v: &i16| i32::from(*v));
}

#[inline(never)]
fn rows_i8(acc: &mut [i32], q: &[i8], cols: usize, col0: usize, x: &[i16]) {
    rows::<_, I8_PAIRED>(acc, q, cols, col0, x, |v: &i8| i32::from(*v));
}

#[inline(never)]
fn rows2_i16(acc: &mut [i32], q: &[i16], cols: usize, col0: usize, xa: &[i16], xb: &[i16]) {
    rows2(acc, q, cols, col0, xa, xb, |v: &i16| i32::from(*v));
}

#[inline(never)]
fn rows2_i8(acc: &mut [i32], q: &[i8], cols: usize, col0: usize, xa: &[i16], xb: &[i16]) {
    rows2(acc, q, cols, col0, xa, xb, |v: &i8| i32::from(*v));
}

#[inline(always)]
fn rows2<T>(
    acc: &mut [i32],
    q: &[T],
    cols: usize,
    col0: usize,
    xa: &[i16],
    xb: &[i16],
    get: impl Fn(&T) -> i32 + Copy,
) {
    if let (Ok(&[a0, a1, a2, a3]), Ok(&[b0, b1, b2, b3])) =
        (<&[i16; 4]>::try_from(xa), <&[i16; 4]>::try_from(xb))
    {
        rows_short(acc, q, cols, col0, &[a0, a1, a2, a3, b0, b1, b2, b3], get);
    } else {
        rows::<_, true>(acc, q, cols, col0, xa, get);
        rows::<_, true>(acc, q, cols, col0 + xa.len(), xb, get);
    }
}

/// i8 rows in pairs on ARMv7-M and later (Cortex-M4: one input load for two `SMLABB`);
/// elsewhere (Cortex-M0, host) one at a time, which needs fewer registers: on the Cortex-M0 the
/// pairs' spills made the step's stack 64 bytes larger. Stable Rust exposes no ARM target
/// feature to `cfg` (`dsp` included), so the test is the atomics that ARMv6-M lacks.
const I8_PAIRED: bool = cfg!(all(target_arch = "arm", target_has_atomic = "32"));

/// Whether `rows` takes its whole-row path: everywhere but on ARMv6-M (no 32-bit atomics, the
/// same test as `I8_PAIRED`).
const WHOLE_ROWS: bool = !cfg!(all(target_arch = "arm", not(target_has_atomic = "32")));

/// `PAIRED`: rows in pairs sharing each input load (i8 weights, which get `LDRSB` + `SMLABB`
/// either way), else one row at a time, four columns per iteration (i16 weights: two `SMLAD`
/// per iteration, 2 instructions per multiply-accumulate in the loop against the pairs' 2.5;
/// measured 56 600 → 55 240 instructions per step; i8 weights measured about 8 000 more this
/// way, so they keep the pairs).
#[inline(always)]
fn rows<T, const PAIRED: bool>(
    acc: &mut [i32],
    q: &[T],
    cols: usize,
    col0: usize,
    x: &[i16],
    get: impl Fn(&T) -> i32 + Copy,
) {
    // Four-column inputs (the forcing, the latent): the input stays in registers and each row
    // is straight-line code, without the loop set-up that costs more than its four products.
    if let Ok(x4) = <&[i16; 4]>::try_from(x) {
        rows_short(acc, q, cols, col0, x4, get);
        return;
    }
    // Longer inputs: rows in pairs, each input pair feeding both (LLVM forms SMLAD for the
    // first row; it pairs each 16-bit load only once, so the second row gets SMLABB/SMLABT on
    // the same input word). Blocks of four rows as two such pairs: one loop test per four
    // rows, measured 1 080 fewer instructions per step than pairs alone; one loop over the four
    // rows sharing each input word measured 9 000 more (no SMLAD, spills).
    let n = x.len();
    if !PAIRED {
        // Whole rows (the recurrent, head and output products): consecutive chunks, without
        // the general path's offsets and bounds tests (Cortex-M4F fixed16 1 120 instructions
        // per step fewer; on the Cortex-M0 340 fewer but 40 bytes more stack, which the 2 KB
        // budget has no room for, so not there), each row's sum started from its accumulator
        // (`SMLAD` adds into it directly, nothing kept across the row's loop: 1 000 fewer).
        if WHOLE_ROWS && col0 == 0 && cols == n && n > 0 {
            for (a, row) in acc.iter_mut().zip(q.chunks_exact(n)) {
                *a = dot4_from(*a, row, x, get);
            }
            return;
        }
        let mut start = col0;
        for a in acc.iter_mut() {
            if let Some(row) = q.get(start..start + n) {
                *a = a.wrapping_add(dot4(row, x, get));
            }
            start += cols;
        }
        return;
    }
    let mut blocks = acc.chunks_exact_mut(4);
    let mut start = col0;
    for a in &mut blocks {
        let row = |i: usize| q.get(start + i * cols..start + i * cols + n);
        if let (Some(w0), Some(w1), Some(w2), Some(w3), [a0, a1, a2, a3]) =
            (row(0), row(1), row(2), row(3), a)
        {
            let (d0, d1) = dot2(w0, w1, x, get);
            let (d2, d3) = dot2(w2, w3, x, get);
            *a0 = a0.wrapping_add(d0);
            *a1 = a1.wrapping_add(d1);
            *a2 = a2.wrapping_add(d2);
            *a3 = a3.wrapping_add(d3);
        }
        start += 4 * cols;
    }
    let mut rest = blocks.into_remainder().chunks_exact_mut(2);
    for a in &mut rest {
        let (r0, r1) = (
            q.get(start..start + n),
            q.get(start + cols..start + cols + n),
        );
        if let (Some(w0), Some(w1), [a0, a1]) = (r0, r1, a) {
            let (d0, d1) = dot2(w0, w1, x, get);
            *a0 = a0.wrapping_add(d0);
            *a1 = a1.wrapping_add(d1);
        }
        start += 2 * cols;
    }
    for a in rest.into_remainder() {
        if let Some(row) = q.get(start..start + n) {
            *a = a.wrapping_add(dot(row, x, get));
        }
    }
}

/// `rows` for an input of exactly `N` columns, unrolled.
#[inline(always)]
fn rows_short<T, const N: usize>(
    acc: &mut [i32],
    q: &[T],
    cols: usize,
    col0: usize,
    x: &[i16; N],
    get: impl Fn(&T) -> i32 + Copy,
) {
    let mut start = col0;
    for a in acc.iter_mut() {
        if let Some(Ok(row)) = q.get(start..start + N).map(<&[T; N]>::try_from) {
            // i8 rows start the sum from the accumulator (Cortex-M4F fixed8 1 040 instructions
            // per step fewer); i16 rows measured 360 more that way.
            let from_acc = core::mem::size_of::<T>() == 1;
            let mut s = if from_acc { *a } else { 0 };
            for (w, &xv) in row.iter().zip(x) {
                s = s.wrapping_add(get(w) * i32::from(xv));
            }
            *a = if from_acc { s } else { a.wrapping_add(s) };
        }
        start += cols;
    }
}

/// Two rows at once: each input pair feeds both.
#[inline(always)]
fn dot2<T>(w0: &[T], w1: &[T], x: &[i16], get: impl Fn(&T) -> i32 + Copy) -> (i32, i32) {
    let (mut s0, mut s1) = (0i32, 0i32);
    let mut ac = w0.chunks_exact(2);
    let mut bc = w1.chunks_exact(2);
    let mut xc = x.chunks_exact(2);
    for ((ap, bp), xp) in (&mut ac).zip(&mut bc).zip(&mut xc) {
        if let (Ok([a0, a1]), Ok([b0, b1]), Ok([x0, x1])) = (
            <&[T; 2]>::try_from(ap),
            <&[T; 2]>::try_from(bp),
            <&[i16; 2]>::try_from(xp),
        ) {
            let (x0, x1) = (i32::from(*x0), i32::from(*x1));
            s0 = s0.wrapping_add((get(a0) * x0).wrapping_add(get(a1) * x1));
            s1 = s1.wrapping_add((get(b0) * x0).wrapping_add(get(b1) * x1));
        }
    }
    for ((av, bv), xv) in ac
        .remainder()
        .iter()
        .zip(bc.remainder())
        .zip(xc.remainder())
    {
        s0 = s0.wrapping_add(get(av) * i32::from(*xv));
        s1 = s1.wrapping_add(get(bv) * i32::from(*xv));
    }
    (s0, s1)
}

/// `Σ_k w[k] · x[k]`, four columns per iteration as two pairs: LLVM gives each pair one 32-bit
/// load of weights, one of inputs and an `SMLAD` (eight columns per iteration measured 2 800
/// instructions per step more: a longer remainder).
#[inline(always)]
fn dot4<T>(w: &[T], x: &[i16], get: impl Fn(&T) -> i32 + Copy) -> i32 {
    dot4_from(0, w, x, get)
}

/// `a0 + Σ_k w[k] · x[k]` as `dot4`, the sum started from `a0`.
#[inline(always)]
fn dot4_from<T>(a0: i32, w: &[T], x: &[i16], get: impl Fn(&T) -> i32 + Copy) -> i32 {
    let mut acc = a0;
    let mut wc = w.chunks_exact(4);
    let mut xc = x.chunks_exact(4);
    for (wp, xp) in (&mut wc).zip(&mut xc) {
        if let (Ok([w0, w1, w2, w3]), Ok([x0, x1, x2, x3])) =
            (<&[T; 4]>::try_from(wp), <&[i16; 4]>::try_from(xp))
        {
            let p0 = (get(w0) * i32::from(*x0)).wrapping_add(get(w1) * i32::from(*x1));
            let p1 = (get(w2) * i32::from(*x2)).wrapping_add(get(w3) * i32::from(*x3));
            acc = acc.wrapping_add(p0).wrapping_add(p1);
        }
    }
    // The study's rows leave one (45 columns) or two (62) columns: for i16 weights straight-line
    // code, no loop set-up (Cortex-M4F fixed16 560 instructions per step fewer); i8 rows (which
    // take this path on the Cortex-M0 only) measured 5 300 more that way and keep the loop.
    let (wr, xr) = (wc.remainder(), xc.remainder());
    if core::mem::size_of::<T>() != 2 {
        return acc.wrapping_add(dot(wr, xr, get));
    }
    let rest = match (wr, xr) {
        ([w0], [x0]) => get(w0) * i32::from(*x0),
        ([w0, w1], [x0, x1]) => (get(w0) * i32::from(*x0)).wrapping_add(get(w1) * i32::from(*x1)),
        ([w0, w1, w2], [x0, x1, x2]) => (get(w0) * i32::from(*x0))
            .wrapping_add(get(w1) * i32::from(*x1))
            .wrapping_add(get(w2) * i32::from(*x2)),
        // Slices of different lengths (the kernel never passes them): the shorter one counts.
        _ => dot(wr, xr, get),
    };
    acc.wrapping_add(rest)
}

/// `Σ_k w[k] · x[k]` in wrapping i32 arithmetic, columns in pairs.
#[inline(always)]
fn dot<T>(w: &[T], x: &[i16], get: impl Fn(&T) -> i32 + Copy) -> i32 {
    let mut acc = 0i32;
    let mut wc = w.chunks_exact(2);
    let mut xc = x.chunks_exact(2);
    for (wp, xp) in (&mut wc).zip(&mut xc) {
        if let (Ok([w0, w1]), Ok([x0, x1])) = (<&[T; 2]>::try_from(wp), <&[i16; 2]>::try_from(xp)) {
            // |w|, |x| ≤ 2¹⁵: each product ≤ 2³⁰, exact.
            let pair = (get(w0) * i32::from(*x0)).wrapping_add(get(w1) * i32::from(*x1));
            acc = acc.wrapping_add(pair);
        }
    }
    for (wv, xv) in wc.remainder().iter().zip(xc.remainder()) {
        acc = acc.wrapping_add(get(wv) * i32::from(*xv));
    }
    acc
}

/// `round(v / 2^s)`, halves rounded up, for `s` in 0..=31, without overflow and without a
/// branch: `⌊v / 2^s⌋` plus the bit just below the cut, which is bit `s` of `2v` (0 for
/// `s = 0`; the shift of `2v` is done on the u32 bits, where the lost top bit of `v` is never
/// the one read).
#[inline(always)]
pub(crate) fn shr_round(v: i32, s: u32) -> i32 {
    let half = ((v as u32) << 1).wrapping_shr(s) & 1;
    v.wrapping_shr(s) + half as i32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dot_products_equal_the_i64_sum_for_every_length_and_both_widths() {
        // Against a second computation in i64 with plain indexing, weights and inputs at the
        // extremes of their types among them.
        for n in 0..20usize {
            let x: Vec<i16> = (0..n)
                .map(|k| {
                    if k % 3 == 0 {
                        i16::MIN
                    } else {
                        (k as i16 * 977) ^ 0x2a5
                    }
                })
                .collect();
            let w16: Vec<i16> = (0..n)
                .map(|k| {
                    if k % 4 == 1 {
                        i16::MIN
                    } else {
                        (k as i16 * -1231) | 1
                    }
                })
                .collect();
            let w8: Vec<i8> = (0..n).map(|k| (k as i8).wrapping_mul(37) | 1).collect();
            let want16: i64 = (0..n).map(|k| i64::from(w16[k]) * i64::from(x[k])).sum();
            let want8: i64 = (0..n).map(|k| i64::from(w8[k]) * i64::from(x[k])).sum();
            let mut acc = [5i32];
            QMatrix::I16(&w16).mul_acc(&mut acc, n, 0, &x);
            assert_eq!(i64::from(acc[0]), want16 + 5, "i16, n = {n}");
            let mut acc = [-5i32];
            QMatrix::I8(&w8).mul_acc(&mut acc, n, 0, &x);
            assert_eq!(i64::from(acc[0]), want8 - 5, "i8, n = {n}");
        }
    }

    #[test]
    fn every_row_count_and_offset_equals_the_i64_sum() {
        // The four-row blocks and the leftover rows, against plain indexing in i64, for row
        // counts around multiples of four, odd and even column counts and offsets. The weights
        // here exceed the loader's accumulator bound, so the sums are compared modulo 2³²
        // (wrapping addition is exact modulo 2³² in any order).
        for rows in 0..11usize {
            for cols in 1..8usize {
                for col0 in 0..cols {
                    let n = cols - col0;
                    let w16: Vec<i16> = (0..rows * cols)
                        .map(|k| {
                            if k % 5 == 2 {
                                i16::MIN
                            } else {
                                (k as i16).wrapping_mul(-2711)
                            }
                        })
                        .collect();
                    let w8: Vec<i8> = (0..rows * cols)
                        .map(|k| (k as i8).wrapping_mul(53))
                        .collect();
                    let x: Vec<i16> = (0..n)
                        .map(|k| {
                            if k % 2 == 0 {
                                i16::MIN
                            } else {
                                (k as i16 * 1013) ^ 0x155
                            }
                        })
                        .collect();
                    let want = |w: &dyn Fn(usize) -> i64, r: usize| -> i64 {
                        (0..n)
                            .map(|k| w(r * cols + col0 + k) * i64::from(x[k]))
                            .sum::<i64>()
                            + r as i64
                    };
                    let mut a16: Vec<i32> = (0..rows as i32).collect();
                    QMatrix::I16(&w16).mul_acc(&mut a16, cols, col0, &x);
                    let mut a8: Vec<i32> = (0..rows as i32).collect();
                    QMatrix::I8(&w8).mul_acc(&mut a8, cols, col0, &x);
                    for r in 0..rows {
                        let tag = format!("{rows} rows, {cols} cols, col0 {col0}, row {r}");
                        assert_eq!(a16[r], want(&|i| i64::from(w16[i]), r) as i32, "i16 {tag}");
                        assert_eq!(a8[r], want(&|i| i64::from(w8[i]), r) as i32, "i8 {tag}");
                    }
                }
            }
        }
    }

    #[test]
    fn paired_and_single_rows_give_the_same_sums() {
        // Both row schedules of `rows` for both widths, whichever one this target's
        // `mul_acc` uses, against each other and against the i64 sum (row counts around the
        // blocks of four, odd and even column counts). These weights exceed the loader's
        // accumulator bound, so the sums are compared modulo 2³², where wrapping addition is
        // exact in any order.
        for n_rows in 0..10usize {
            for cols in [1usize, 3, 4, 5, 8, 45, 62] {
                let w16: Vec<i16> = (0..n_rows * cols)
                    .map(|k| (k as i16).wrapping_mul(-1777) ^ 0x1234)
                    .collect();
                let w8: Vec<i8> = (0..n_rows * cols)
                    .map(|k| (k as i8).wrapping_mul(41))
                    .collect();
                let x: Vec<i16> = (0..cols)
                    .map(|k| (k as i16).wrapping_mul(3331) ^ -0x2c7)
                    .collect();
                let sum = |w: &dyn Fn(usize) -> i64, r: usize| -> i32 {
                    (0..cols)
                        .map(|k| w(r * cols + k) * i64::from(x[k]))
                        .sum::<i64>() as i32
                };
                let get16 = |v: &i16| i32::from(*v);
                let get8 = |v: &i8| i32::from(*v);
                let mut p16 = vec![0i32; n_rows];
                let mut s16 = vec![0i32; n_rows];
                rows::<_, true>(&mut p16, &w16, cols, 0, &x, get16);
                rows::<_, false>(&mut s16, &w16, cols, 0, &x, get16);
                let mut p8 = vec![0i32; n_rows];
                let mut s8 = vec![0i32; n_rows];
                rows::<_, true>(&mut p8, &w8, cols, 0, &x, get8);
                rows::<_, false>(&mut s8, &w8, cols, 0, &x, get8);
                for r in 0..n_rows {
                    let want16 = sum(&|i| i64::from(w16[i]), r);
                    let want8 = sum(&|i| i64::from(w8[i]), r);
                    let tag = format!("{n_rows} rows, {cols} cols, row {r}");
                    assert_eq!((p16[r], s16[r]), (want16, want16), "i16 {tag}");
                    assert_eq!((p8[r], s8[r]), (want8, want8), "i8 {tag}");
                }
            }
        }
    }

    #[test]
    fn split_inputs_equal_one_product_over_the_joined_input() {
        // mul_acc2 against mul_acc over the concatenated input, for the eight-column path
        // (4 + 4) and the general one, i16 and i8 weights, 0..9 rows.
        for (na, nb, col0) in [
            (4usize, 4usize, 0usize),
            (4, 4, 3),
            (3, 5, 1),
            (4, 2, 0),
            (1, 4, 2),
        ] {
            let cols = col0 + na + nb + 2;
            for rows in 0..9usize {
                let w16: Vec<i16> = (0..rows * cols)
                    .map(|k| (k as i16).wrapping_mul(-3001) | 1)
                    .collect();
                let w8: Vec<i8> = (0..rows * cols)
                    .map(|k| (k as i8).wrapping_mul(29) ^ 0x41)
                    .collect();
                let x: Vec<i16> = (0..na + nb).map(|k| (k as i16 * 4099) ^ -0x3b1).collect();
                let (xa, xb) = x.split_at(na);
                let mut want: Vec<i32> = (0..rows as i32).map(|r| 7 * r).collect();
                let mut got = want.clone();
                QMatrix::I16(&w16).mul_acc(&mut want, cols, col0, &x);
                QMatrix::I16(&w16).mul_acc2(&mut got, cols, col0, xa, xb);
                assert_eq!(got, want, "i16 {na} + {nb} at {col0}, {rows} rows");
                let mut want: Vec<i32> = (0..rows as i32).collect();
                let mut got = want.clone();
                QMatrix::I8(&w8).mul_acc(&mut want, cols, col0, &x);
                QMatrix::I8(&w8).mul_acc2(&mut got, cols, col0, xa, xb);
                assert_eq!(got, want, "i8 {na} + {nb} at {col0}, {rows} rows");
            }
        }
    }

    #[test]
    fn mul_acc_uses_the_column_offset() {
        // [[1, 2, 3], [4, -5, 6]] at column 1 with x = [10, 100]: [2·10 + 3·100, −5·10 + 6·100].
        let mut acc = [1, 2];
        QMatrix::I16(&[1, 2, 3, 4, -5, 6]).mul_acc(&mut acc, 3, 1, &[10, 100]);
        assert_eq!(acc, [321, 552]);
    }

    #[test]
    fn rounding_shift_rounds_halves_up_and_never_overflows() {
        // Against f64 (exact for these values) for every shift, halves and the extremes of
        // i32 among the values.
        let values = [
            -7i32,
            -6,
            -5,
            -4,
            -3,
            -2,
            -1,
            0,
            1,
            2,
            3,
            5,
            6,
            7,
            1 << 20,
            -(1 << 20),
        ];
        let extremes = [
            i32::MIN,
            i32::MIN + 1,
            i32::MAX - 1,
            i32::MAX,
            0x4000_0000,
            -0x4000_0001,
        ];
        for v in values.into_iter().chain(extremes) {
            for s in 0..32u32 {
                let want = (f64::from(v) / 2f64.powi(s as i32) + 0.5).floor();
                assert_eq!(f64::from(shr_round(v, s)), want, "{v} >> {s}");
            }
        }
        assert_eq!(shr_round(i32::MAX, 1), 1 << 30);
        assert_eq!(shr_round(i32::MIN, 31), -1);
        assert_eq!(shr_round(i32::MAX, 31), 1);
    }
}
