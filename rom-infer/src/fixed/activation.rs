//! σ and tanh in integer arithmetic: one table of tanh on [0, 8] and linear interpolation.
//!
//! Input: a pre-activation in Q16 (`x = q / 2¹⁶`, any i32); output: Q15 (`y = q / 2¹⁵`, i16).
//! tanh is odd, so the table is defined on |x| ∈ [0, 8] in steps of 1/64 (513 entries,
//! `T[i] = round(tanh(i / 64) · 2¹⁵)`, capped at 32767) and the result's sign is x's; beyond 8
//! the result is ±32767 (1 − tanh 8 = 2.3e-7, under 0.01 of a Q15 step). σ(x) = (1 + tanh(x/2))
//! / 2 uses the same table at half the input. The step reads a mirrored copy over [−8, 8]
//! (1 025 entries, 2 050 bytes of flash), which computes the same values with fewer
//! instructions (no |x|, no sign restored; see `tanh_frac`).
//!
//! Error against the exact function, in Q15 steps (2⁻¹⁵ ≈ 3.05e-5), for every input:
//! tanh ≤ 1.77 (linear interpolation h²/8 · max|tanh″| = (1/64)²/8 · 0.770 = 0.77, table
//! rounding 0.5, interpolation rounding 0.5; measured over every Q16 input in [−9, 9]: 1.53),
//! σ ≤ 1.39 (half of tanh's plus the final halving 0.5). The f32 engine's σ and tanh are in
//! `crate::activation`; the trainer's f64 ones in `rom-train/src/model/activation.rs`.

/// Fraction bits of the table's step: 1/64.
const STEP_BITS: u32 = 6;
/// Table intervals: [0, 8] in steps of 1/64.
const INTERVALS: usize = 512;

/// `T[i] = min(32767, round(tanh(i / 64) · 32768))`, i = 0..=512 (checked against f64 tanh by
/// the tests below).
#[rustfmt::skip]
pub(crate) const TANH_Q15: [i16; INTERVALS + 1] = [
    0, 512, 1024, 1535, 2045, 2555, 3063, 3570, 4075, 4578, 5079, 5577,
    6073, 6566, 7056, 7542, 8025, 8505, 8980, 9452, 9919, 10382, 10840, 11294,
    11743, 12186, 12625, 13058, 13486, 13909, 14326, 14737, 15143, 15542, 15936, 16324,
    16706, 17082, 17452, 17816, 18173, 18525, 18870, 19209, 19542, 19869, 20189, 20504,
    20813, 21115, 21411, 21702, 21986, 22265, 22538, 22804, 23066, 23321, 23571, 23815,
    24054, 24287, 24516, 24738, 24956, 25168, 25376, 25578, 25776, 25969, 26157, 26340,
    26519, 26694, 26864, 27029, 27191, 27348, 27502, 27651, 27797, 27938, 28076, 28211,
    28341, 28469, 28592, 28713, 28830, 28944, 29055, 29163, 29268, 29370, 29470, 29566,
    29660, 29751, 29840, 29926, 30010, 30091, 30170, 30247, 30322, 30394, 30465, 30533,
    30600, 30664, 30727, 30788, 30847, 30904, 30960, 31014, 31067, 31118, 31167, 31215,
    31262, 31307, 31351, 31394, 31435, 31476, 31515, 31553, 31589, 31625, 31659, 31693,
    31726, 31757, 31788, 31817, 31846, 31874, 31901, 31928, 31953, 31978, 32002, 32025,
    32048, 32070, 32091, 32112, 32132, 32151, 32170, 32188, 32206, 32223, 32240, 32256,
    32271, 32287, 32301, 32316, 32329, 32343, 32356, 32368, 32381, 32392, 32404, 32415,
    32426, 32436, 32447, 32456, 32466, 32475, 32484, 32493, 32501, 32509, 32517, 32525,
    32532, 32540, 32547, 32553, 32560, 32566, 32573, 32579, 32584, 32590, 32596, 32601,
    32606, 32611, 32616, 32620, 32625, 32629, 32634, 32638, 32642, 32646, 32649, 32653,
    32657, 32660, 32663, 32667, 32670, 32673, 32676, 32678, 32681, 32684, 32686, 32689,
    32691, 32694, 32696, 32698, 32700, 32702, 32704, 32706, 32708, 32710, 32712, 32714,
    32715, 32717, 32718, 32720, 32721, 32723, 32724, 32726, 32727, 32728, 32729, 32731,
    32732, 32733, 32734, 32735, 32736, 32737, 32738, 32739, 32740, 32741, 32741, 32742,
    32743, 32744, 32745, 32745, 32746, 32747, 32747, 32748, 32749, 32749, 32750, 32750,
    32751, 32751, 32752, 32752, 32753, 32753, 32754, 32754, 32755, 32755, 32755, 32756,
    32756, 32757, 32757, 32757, 32758, 32758, 32758, 32759, 32759, 32759, 32759, 32760,
    32760, 32760, 32760, 32761, 32761, 32761, 32761, 32762, 32762, 32762, 32762, 32762,
    32762, 32763, 32763, 32763, 32763, 32763, 32763, 32764, 32764, 32764, 32764, 32764,
    32764, 32764, 32764, 32765, 32765, 32765, 32765, 32765, 32765, 32765, 32765, 32765,
    32765, 32765, 32766, 32766, 32766, 32766, 32766, 32766, 32766, 32766, 32766, 32766,
    32766, 32766, 32766, 32766, 32766, 32766, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
    32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767, 32767,
];

/// The table over the whole interval [−8, 8]: `TANH_FULL[512 + k] = T[k]` and
/// `TANH_FULL[512 − k] = −T[k]`, so a lookup needs neither |x| nor the sign restored after it.
static TANH_FULL: [i16; 2 * INTERVALS + 1] = mirror(&TANH_Q15);

// Only ever evaluated at compile time (the `static` above): an index out of range would be a
// build error, never a run-time panic.
#[allow(clippy::indexing_slicing)]
const fn mirror(half: &[i16; INTERVALS + 1]) -> [i16; 2 * INTERVALS + 1] {
    let mut full = [0i16; 2 * INTERVALS + 1];
    let mut k = 0;
    while k <= INTERVALS {
        full[INTERVALS + k] = half[k];
        full[INTERVALS - k] = -half[k];
        k += 1;
    }
    full
}

/// tanh of `x / 2^frac_bits` in Q15, for `frac_bits` ≥ 6 + 1: `sign(x) · (T[i] + ⌊(T[i+1] −
/// T[i]) · f / 2^s + ½⌋)` with `|x| = i · 2^s + f`, `s = frac_bits − 6`, and ±32767 for
/// |x| ≥ 8 (FORMAT.md).
///
/// Computed from the left node of `x`'s interval in the mirrored table: for `x < 0` the node
/// below is `−T[i+1]`, the fraction `2^s − f`, and a rounding constant one less than `2^(s−1)`
/// turns the interpolation from below into exactly the negated interpolation from `|x|` (if
/// `(T[i+1] − T[i]) · f + 2^(s−1) = q · 2^s + r`, then `2^(s−1) − 1 − (T[i+1] − T[i]) · f =
/// −q · 2^s + (2^s − 1 − r)`, which floors to `−q`). Clamping `x` to `[−8, 8)` gives the
/// saturated values, since the table ends in `T[511] = T[512] = 32767`.
#[inline(always)]
fn tanh_frac(x: i32, frac_bits: u32) -> i16 {
    let shift = frac_bits - STEP_BITS;
    let lim = (INTERVALS as i32) << shift;
    let u = (x.clamp(-lim, lim - 1) + lim) as u32;
    let idx = (u >> shift) as usize;
    let fr = (u & ((1 << shift) - 1)) as i32;
    // idx ≤ 2·INTERVALS − 1, so both entries exist; the fallback is never taken.
    let (t0, t1) = match TANH_FULL.get(idx..idx + 2) {
        Some(&[t0, t1]) => (i32::from(t0), i32::from(t1)),
        _ => (0, 0),
    };
    // |t1 − t0| ≤ 512 and fr < 2^shift ≤ 2^11: the product fits easily.
    let round = (1 << (shift - 1)) + (x >> 31);
    (t0 + (((t1 - t0) * fr + round) >> shift)) as i16
}

/// tanh(x) for `x` in Q16, result in Q15 (within 1.77 Q15 steps of the exact value).
#[inline(always)]
pub(crate) fn tanh_q(x: i32) -> i16 {
    tanh_frac(x, 16)
}

/// σ(x) = (1 + tanh(x / 2)) / 2 for `x` in Q16, result in Q15 ∈ [0, 32767] (within 1.39 Q15
/// steps of the exact value).
#[inline(always)]
pub(crate) fn sigmoid_q(x: i32) -> i16 {
    // x / 2 in Q16 is x itself read as Q17: no precision lost.
    // (2¹⁵ + t) / 2 is a multiple of 1/2: flooring it costs at most half a step, like rounding,
    // and keeps σ(−∞) = 0 and σ(+∞) = 32767.
    let t = i32::from(tanh_frac(x, 17));
    ((32768 + t) >> 1) as i16
}

#[cfg(test)]
mod tests {
    use super::*;

    const Q15: f64 = 32768.0;

    #[test]
    fn the_table_is_tanh_rounded() {
        // Second computation of the table from f64 tanh: any typo in the literal shows here.
        for (i, &t) in TANH_Q15.iter().enumerate() {
            let want = ((i as f64 / 64.0).tanh() * Q15).round().min(32767.0);
            assert_eq!(f64::from(t), want, "entry {i}");
        }
    }

    /// The documented lookup, from |x| and the half table, with the sign restored at the end.
    fn tanh_from_abs(x: i32, frac_bits: u32) -> i16 {
        let shift = frac_bits - STEP_BITS;
        let a = x.unsigned_abs();
        let idx = (a >> shift) as usize;
        let y = if idx + 1 < TANH_Q15.len() {
            let (t0, t1) = (i32::from(TANH_Q15[idx]), i32::from(TANH_Q15[idx + 1]));
            let fr = (a & ((1 << shift) - 1)) as i32;
            t0 + (((t1 - t0) * fr + (1 << (shift - 1))) >> shift)
        } else {
            32767
        };
        (if x < 0 { -y } else { y }) as i16
    }

    #[test]
    fn the_mirrored_table_computes_the_documented_lookup_for_every_input() {
        // Against the lookup written from |x| (FORMAT.md's formula), for every Q16 (tanh) and
        // Q17 (σ) input in [−10, 10], which covers both saturations, and the extremes of i32.
        for frac_bits in [16u32, 17] {
            let lim = 10i32 << frac_bits;
            let extremes = [i32::MIN, i32::MIN + 1, -1, 0, 1, i32::MAX - 1, i32::MAX];
            for x in (-lim..=lim).chain(extremes) {
                assert_eq!(
                    tanh_frac(x, frac_bits),
                    tanh_from_abs(x, frac_bits),
                    "x = {x}, {frac_bits} fraction bits"
                );
            }
        }
    }

    #[test]
    fn tanh_and_sigmoid_are_within_their_stated_error_for_every_input() {
        // Every Q16 input in [−9, 9] (1.2 million values), against f64.
        let (mut worst_t, mut worst_s) = (0.0f64, 0.0f64);
        for q in -9 * 65536..=9 * 65536 {
            let x = f64::from(q) / 65536.0;
            worst_t = worst_t.max((f64::from(tanh_q(q)) - x.tanh() * Q15).abs());
            let s = 1.0 / (1.0 + (-x).exp());
            worst_s = worst_s.max((f64::from(sigmoid_q(q)) - s * Q15).abs());
        }
        assert!(worst_t <= 1.77, "tanh: {worst_t} Q15 steps");
        assert!(worst_s <= 1.39, "sigmoid: {worst_s} Q15 steps");
        // Saturation, symmetry and the extremes of i32.
        assert_eq!((tanh_q(0), sigmoid_q(0)), (0, 16384));
        assert_eq!((tanh_q(i32::MAX), tanh_q(i32::MIN)), (32767, -32767));
        assert_eq!((sigmoid_q(i32::MAX), sigmoid_q(i32::MIN)), (32767, 0));
        for q in [1, 77, 65536, 300_000] {
            assert_eq!(tanh_q(-q), -tanh_q(q));
        }
    }

    #[test]
    fn both_are_monotone() {
        let (mut pt, mut ps) = (tanh_q(-10 * 65536), sigmoid_q(-20 * 65536));
        for q in (-10 * 65536..=10 * 65536).step_by(3) {
            let (t, s) = (tanh_q(q), sigmoid_q(2 * q));
            assert!(t >= pt && s >= ps, "at {q}");
            (pt, ps) = (t, s);
        }
    }
}
