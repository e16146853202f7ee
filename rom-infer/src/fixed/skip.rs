//! The latent skip in integers (FORMAT.md, "Latent skip (version 4)"): each term the product
//! of its factors in Q15 of the engine's input unit `s / R` (the Q15 inputs and play outputs
//! the gates see), rounded after every product, then weighted into the head rows'
//! accumulators with weights that share the head rows' exponents. The loader's accumulator
//! bound covers the head row and its skip weights together, so no sum can overflow.

use super::kernel::{shr_round, QMatrix};
use crate::format::{SKIP_FACTORS, SKIP_NO_FACTOR};
use crate::load::{SkipView, SkipWeights};

/// 1 in Q15, the empty product (a constant term).
const ONE: i32 = 1 << 15;

/// Term `m = Π v[q]` in Q15: from `2¹⁵`, `m ← (m · v) >>ᵣ 15` per factor. With |m|, |v| ≤ 2¹⁵
/// the product stays within ±2³⁰ and the result within ±2¹⁵ (−2¹⁵ · −2¹⁵ gives +2¹⁵, one
/// above i16: kept as i32, and the bound assumes |input| ≤ 2¹⁵). `s` then the play outputs `y`.
#[inline(always)]
pub(crate) fn term(factors: &[u16], s: &[i16], y: &[i16]) -> i32 {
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
        m = shr_round(m * i32::from(v.copied().unwrap_or(0)), 15);
    }
    m
}

/// `acc[l] += w[l][t] · m_t` for every term `t` and head row `l` (before the head's
/// requantisation), term by term: no buffer of `terms` values.
#[inline(never)]
pub(crate) fn add(acc: &mut [i32], skip: Option<&SkipView<'_>>, s: &[i16], y: &[i16]) {
    let Some(SkipView {
        terms,
        factors,
        w: SkipWeights::Fixed(w),
    }) = skip
    else {
        return;
    };
    for (t, f) in factors.chunks_exact(SKIP_FACTORS).enumerate() {
        let m = term(f, s, y);
        for (l, a) in acc.iter_mut().enumerate() {
            let q = match w {
                QMatrix::I16(q) => q.get(l * terms + t).map_or(0, |&v| i32::from(v)),
                QMatrix::I8(q) => q.get(l * terms + t).map_or(0, |&v| i32::from(v)),
            };
            *a += q * m;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terms_round_after_each_product_and_the_empty_product_is_one() {
        let s = [16384i16, -32768, 3];
        let y = [-12000i16];
        assert_eq!(term(&[SKIP_NO_FACTOR; 3], &s, &y), 32768);
        assert_eq!(term(&[0, SKIP_NO_FACTOR, SKIP_NO_FACTOR], &s, &y), 16384);
        // 0.5 · 0.5 · 0.5 = 0.125 exactly.
        assert_eq!(term(&[0, 0, 0], &s, &y), 4096);
        // (−1)² = 1: 2¹⁵, one above i16, kept.
        assert_eq!(term(&[1, 1, SKIP_NO_FACTOR], &s, &y), 32768);
        // 3 · 3 / 2¹⁵ = 2.7e-4 rounds to 0; play output index 3 → y[0].
        assert_eq!(term(&[2, 2, SKIP_NO_FACTOR], &s, &y), 0);
        assert_eq!(term(&[3, 0, SKIP_NO_FACTOR], &s, &y), -6000);
        // Rounding half up: (−12000 · 16384) / 2¹⁵ = −6000 exactly; (−1 · 16384) / 2¹⁵ = −0.5 → 0.
        assert_eq!(shr_round(-16384, 15), 0);
    }
}
