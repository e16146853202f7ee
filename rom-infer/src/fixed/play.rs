//! The play stage in integers (FORMAT.md, "Play operators and envelope (version 3)" and "Play
//! mix (version 5)"): each operator clamps its Q15 output into its input ± its threshold,
//! exactly. Without a mix operator `(c, j)` reads the channel's input `s_q[c]` (unit `s_c / R_c`);
//! with one, operator `o` reads its own combination
//! `u_q[o] = sat16((Σ_k m_q[o][k] · s_q[k]) >>ᵣ 15)` of the inputs, in its own unit
//! `u_o / R_o` (`R_o = Σ_k |w[o][k]| · R_k`), with Q15 weights `m_q = round(w · R_k / R_o · 2¹⁵)`.
//! The sum is exact in i32: every product is at most 2³⁰ and the loader has checked
//! `Σ_k |m_q[o][k]| · 2¹⁵ ≤ 2³¹ − 1` for every row (see [`MIX_MAX`], `check_mix`).

/// Largest |mix weight| in Q15: 1, the most one channel can weigh in a combination whose
/// absolute weights (times the channel ranges) sum to the operator's range.
pub(crate) const MIX_MAX: i32 = 1 << 15;

/// `floor(v / 2¹⁵ + 1/2)` saturated to i16: a Q30 sum back to a Q15 input.
#[inline(always)]
fn to_input(acc: i32) -> i32 {
    // acc ≤ 2³¹ − 1 (the loader's bound), so acc + 2¹⁴ may wrap only at the very top, where
    // the wrapped value would be negative: saturate the addition instead.
    (acc.saturating_add(1 << 14) >> 15).clamp(-32768, 32767)
}

/// A mixed operator's input `u_q = sat16((Σ_k m[k] · x[k]) >>ᵣ 15)`: `m` one row of the mix,
/// `x` the Q15 inputs (the step's `s_q`, or the rest inputs at a reset). Products and sum in
/// i32 with wrapping adds, which the loader's row bound keeps from ever wrapping.
#[inline(always)]
pub(crate) fn mix<T: Copy + Into<i32>>(m: &[i32], x: &[T]) -> i32 {
    let mut acc = 0i32;
    for (&w, &v) in m.iter().zip(x) {
        acc = acc.wrapping_add(w.wrapping_mul(v.into()));
    }
    to_input(acc)
}

/// One operator: `y ← clamp(y, u − r, u + r)`, then within i16 (a no-op for a valid file:
/// `y` stays in the hull of its start and every input so far).
#[inline(always)]
pub(crate) fn clamp_play(prev: i32, u: i32, r: i32) -> i32 {
    let (lo, hi) = (u - r, u + r);
    // Comparisons, not `clamp`, which would assert lo ≤ hi (true: r ≥ 0 at load).
    let v = if prev > hi {
        hi
    } else if prev < lo {
        lo
    } else {
        prev
    };
    v.clamp(-32768, 32767)
}

/// The load-time check of a fixed-point mix: every weight within ±[`MIX_MAX`]
/// (`Error::OutOfRange`, field `play_mix`, index of the weight) and every row within the
/// accumulator bound `Σ_k |m_q[o][k]| · 2¹⁵ ≤ 2³¹ − 1` (`Error::AccumulatorOverflow`, field
/// `play_mix`, row = operator), so that [`mix`] is exact for any i16 inputs.
pub(crate) fn check_mix(m: &[i32], forcing: usize) -> Result<(), crate::error::Error> {
    use crate::error::Error;
    if let Some(index) = m.iter().position(|v| !(-MIX_MAX..=MIX_MAX).contains(v)) {
        return Err(Error::OutOfRange {
            field: "play_mix",
            index,
        });
    }
    for (row, w) in m.chunks(forcing.max(1)).enumerate() {
        // At most 2¹⁶ weights of 2¹⁵: far inside u64.
        let l1: u64 = w.iter().map(|v| u64::from(v.unsigned_abs())).sum();
        if l1 << 15 > i32::MAX as u64 {
            return Err(Error::AccumulatorOverflow {
                field: "play_mix",
                row,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mix in i64 from its definition, `floor(Σ m·x / 2¹⁵ + 1/2)` saturated: the second
    /// computation [`mix`] is checked against.
    fn mix_i64(m: &[i32], x: &[i16]) -> i32 {
        let acc: i64 = m
            .iter()
            .zip(x)
            .map(|(&w, &v)| i64::from(w) * i64::from(v))
            .sum();
        ((acc + (1 << 14)).div_euclid(1 << 15)).clamp(-32768, 32767) as i32
    }

    #[test]
    fn the_integer_mix_is_the_rounded_q15_combination() {
        // By hand: 0.5 · 1000 + 0.25 · (−2000) + 1 · 3 = 3 (Q15 weights 16384, 8192, 32768).
        assert_eq!(mix(&[16384, 8192, 32768], &[1000i16, -2000, 3]), 3);
        // A unit row is the channel itself, bit for bit: the unmixed operator's input.
        for s in [-32768i16, -1, 0, 1, 12345, 32767] {
            assert_eq!(mix(&[0, MIX_MAX, 0], &[7i16, s, -9]), i32::from(s));
        }
        // Rounding halves up: 1 · 2¹⁴ / 2¹⁵ = 0.5 → 1; −0.5 → 0; −0.5 − 2⁻¹⁵ → −1.
        assert_eq!(mix(&[1], &[16384i16]), 1);
        assert_eq!(mix(&[-1], &[16384i16]), 0);
        assert_eq!(mix(&[-1, -1], &[16384i16, 1]), -1);
        // Saturation: two full channels at +1 sum to 2, held at the i16 limit.
        assert_eq!(mix(&[MIX_MAX, MIX_MAX], &[32767i16, 32767]), 32767);
        assert_eq!(mix(&[MIX_MAX, MIX_MAX], &[-32768i16, -32768]), -32768);
        // The rest inputs are i32 values of the i16 range: the same arithmetic.
        assert_eq!(mix(&[16384, 8192, 32768], &[1000i32, -2000, 3]), 3);
    }

    #[test]
    fn the_integer_mix_equals_an_i64_computation_at_the_bound_and_beyond() {
        // Deterministic pseudo-random rows, and the worst rows the loader accepts:
        // Σ|m| = 65535 with every input at ±2¹⁵.
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        for case in 0..20_000 {
            let f = 1 + (next() % 6) as usize;
            let m: Vec<i32> = (0..f)
                .map(|_| (next() % (2 * MIX_MAX as u64 + 1)) as i32 - MIX_MAX)
                .collect();
            let x: Vec<i16> = (0..f).map(|_| next() as i16).collect();
            let l1: u64 = m.iter().map(|v| u64::from(v.unsigned_abs())).sum();
            if l1 << 15 <= i32::MAX as u64 {
                assert_eq!(mix(&m, &x), mix_i64(&m, &x), "case {case}: {m:?} {x:?}");
                assert!(check_mix(&m, f).is_ok());
            } else {
                assert!(check_mix(&m, f).is_err(), "case {case}: {m:?}");
            }
        }
        let worst = [32768, 32767];
        for x in [[32767i16, 32767], [-32768, -32768], [-32768, 32767]] {
            assert_eq!(mix(&worst, &x), mix_i64(&worst, &x), "{x:?}");
        }
        assert!(check_mix(&worst, 2).is_ok());
    }

    #[test]
    fn the_mix_check_names_the_weight_and_the_row() {
        use crate::error::Error;
        assert_eq!(
            check_mix(&[0, 0, 0, MIX_MAX + 1], 2),
            Err(Error::OutOfRange {
                field: "play_mix",
                index: 3
            })
        );
        assert_eq!(
            check_mix(&[1, 2, MIX_MAX, MIX_MAX], 2),
            Err(Error::AccumulatorOverflow {
                field: "play_mix",
                row: 1
            })
        );
        assert!(check_mix(&[MIX_MAX, MIX_MAX - 1, -MIX_MAX, 0], 2).is_ok());
    }

    #[test]
    fn an_operator_moves_only_outside_its_dead_band() {
        assert_eq!(clamp_play(0, 100, 30), 70);
        assert_eq!(clamp_play(80, 100, 30), 80);
        assert_eq!(clamp_play(200, 100, 30), 130);
        // A threshold of 2¹⁶ never moves; the result stays in i16.
        assert_eq!(clamp_play(-5, 32767, 1 << 16), -5);
        assert_eq!(clamp_play(32767, -32768, 0), -32768);
    }
}
