//! The latent skip in integers (FORMAT.md, "Latent skip (version 4)"): each term the product
//! of its factors in Q15 of the engine's input unit `s / R` (the Q15 inputs and play outputs
//! the gates see) computed in Q24, rounded after every product; per head row an i64 sum of
//! weight × term (|q| < 2²⁴, |m| ≤ 2²⁴, at most 2¹³ terms: below 2⁶¹, so it cannot overflow for
//! any file), brought to Q15 with the row's own exponent (−31..=0) and added to the head's Q15 output before the
//! clamp. A sum of its own rather than the head's i32 accumulator: a folded cubic term carries
//! `R³`, and a few hundred of them would force a coarse exponent on the head row, or exceed the
//! i32 bound altogether; i32 weights because a fitted skip's weights cancel each other, so
//! i16 or i8 ones lose the sum (measured: a hysteretic model's 0.5 % NMSE became 40 % with i16).

use crate::format::{SKIP_FACTORS, SKIP_NO_FACTOR};
use crate::load::{SkipView, SkipWeights};

/// Fraction bits of a term: Q24, so that a term's rounding (2⁻²⁵) stays far below the
/// inputs' Q15 step even after a few hundred terms with cancelling weights are summed.
pub(crate) const TERM_BITS: u32 = 24;
/// 1 in Q24, the empty product (a constant term).
const ONE: i64 = 1 << TERM_BITS;
/// Largest |weight| a file may hold (checked at load): with |m| ≤ 2²⁴ and at most 2¹³ terms
/// the i64 sum stays below 2⁶¹.
pub(crate) const W_MAX: i32 = (1 << 24) - 1;

/// Term `m = Π v[q]` in Q24 of the engine's unit `s / R`: from `2²⁴`, `m ← (m · v) >>ᵣ 15`
/// per Q15 factor (i64; |m| ≤ 2²⁴ throughout). `s` then the play outputs `y`.
#[inline(always)]
pub(crate) fn term(factors: &[u16], s: &[i16], y: &[i16]) -> i64 {
    let mut m = ONE;
    for &q in factors {
        if q == SKIP_NO_FACTOR {
            break;
        }
        let q = usize::from(q);
        let v = match q.checked_sub(s.len()) {
            None => s.get(q),
            Some(j) => y.get(j),
        };
        m = shr_round64(m * i64::from(v.copied().unwrap_or(0)), 15);
    }
    m
}

/// `z[l] += (Σ_t w[l][t] · m_t) >>ᵣ (9 − e[l])` for every head row `l` (its Q15 output after
/// requantisation, before the clamp), saturated to i32; the sum in i64, term by term: no
/// buffer of `terms` values.
#[inline(never)]
pub(crate) fn add(z: &mut [i32], skip: Option<&SkipView<'_>>, s: &[i16], y: &[i16]) {
    let Some(SkipView {
        terms,
        factors,
        w: SkipWeights::Fixed { w, e },
    }) = skip
    else {
        return;
    };
    let mut acc = [0i64; MAX_LATENT_BLOCK];
    // Rows in blocks, so each term is computed once per block of rows (one block for any
    // latent up to MAX_LATENT_BLOCK, the study's 4 included).
    let mut r0 = 0;
    for zb in z.chunks_mut(MAX_LATENT_BLOCK) {
        acc.fill(0);
        for (t, f) in factors.chunks_exact(SKIP_FACTORS).enumerate() {
            let m = term(f, s, y);
            for (l, a) in acc.iter_mut().enumerate().take(zb.len()) {
                let i = (r0 + l) * terms + t;
                *a += w.get(i).map_or(0, |&v| i64::from(v)) * m;
            }
        }
        for (l, (zv, &a)) in zb.iter_mut().zip(&acc).enumerate() {
            // Q24 term × weight in 2^e units → Q15: a shift by 24 − 15 − e (9..=40).
            let shift = e.get(r0 + l).map_or(0, |&v| 9 - i32::from(v)).clamp(9, 40) as u32;
            let v = shr_round64(a, shift) + i64::from(*zv);
            *zv = v.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32;
        }
        r0 += zb.len();
    }
}

/// Head rows whose skip sums are kept at once (stack: 8 bytes each).
const MAX_LATENT_BLOCK: usize = 8;

/// `floor(v / 2^s + 1/2)` in i64 (`s` ≤ 40, |v| < 2⁶²: no overflow).
#[inline(always)]
fn shr_round64(v: i64, s: u32) -> i64 {
    if s == 0 {
        v
    } else {
        (v + (1i64 << (s - 1))) >> s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terms_round_after_each_product_and_the_empty_product_is_one() {
        let s = [16384i16, -32768, 3];
        let y = [-12000i16];
        let one = 1i64 << 24;
        assert_eq!(term(&[SKIP_NO_FACTOR; 3], &s, &y), one);
        assert_eq!(term(&[0, SKIP_NO_FACTOR, SKIP_NO_FACTOR], &s, &y), one / 2);
        // 0.5³ = 0.125 exactly; (−1)² = 1.
        assert_eq!(term(&[0, 0, 0], &s, &y), one / 8);
        assert_eq!(term(&[1, 1, SKIP_NO_FACTOR], &s, &y), one);
        // 3 · 3 / 2³⁰ · 2²⁴ = 9 / 64 rounds to 0; 3 · 2²⁴ / 2¹⁵ = 1536; play index 3 → y[0].
        assert_eq!(term(&[2, 2, SKIP_NO_FACTOR], &s, &y), 0);
        assert_eq!(term(&[2, SKIP_NO_FACTOR, SKIP_NO_FACTOR], &s, &y), 1536);
        assert_eq!(term(&[3, 0, SKIP_NO_FACTOR], &s, &y), -12000 * 256);
        // Rounding half up: −0.5 → 0, 0.5 → 1.
        assert_eq!(shr_round64(-16384, 15), 0);
        assert_eq!(shr_round64(16384, 15), 1);
        assert_eq!(shr_round64(-(1 << 40) - 1, 15), -(1 << 25));
    }
}
