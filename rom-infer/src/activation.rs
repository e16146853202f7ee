//! The LSTM's and decoder's nonlinearities, σ and tanh, from one branch-free f32 exponential.
//!
//! Why not `libm::expf` / `libm::tanhf`: they are correct to < 1 ulp but cost about 8 and 12 ns
//! per call on the host and 45–65 instructions on a Cortex-M4F, and a study step needs 287 of
//! them (180 gates, 45 cell tanh, 62 decoder tanh): 2.9 µs on the host alone, over the whole step
//! budget. This exponential uses only IEEE-754 `+ − × ÷`, comparisons and bit moves (Rust never
//! contracts `a * b + c` into a fused multiply-add), so like libm it computes the same bits on
//! every IEEE target, host and microcontroller; it is accurate to a few ulp, far below the
//! model's own error.
//!
//! The trainer's f64 counterparts, built the same way (Cody–Waite reduction, polynomial, 2^k from
//! the exponent bits), are in `rom-train/src/model/activation.rs`; both compute the σ and tanh of
//! `docs/rom-math.md`.

/// log₂ e.
const LOG2_E: f32 = core::f32::consts::LOG2_E;
/// ln 2 split Cody–Waite style: `LN2_HI` has 16 significant bits, so `k · LN2_HI` is exact for
/// the |k| ≤ 127 used here (the same split as FreeBSD's `expf`).
const LN2_HI: f32 = f32::from_bits(0x3f31_7200);
const LN2_LO: f32 = f32::from_bits(0x35bf_be8e);
/// 1.5 · 2²³: adding and subtracting it rounds an f32 of magnitude < 2²² to the nearest integer
/// (ties to even) in the default rounding mode.
const ROUND: f32 = 12_582_912.0;
/// Input range of [`exp`]: e^±80 and the quantities σ and tanh derive from it stay normal
/// (no subnormals, whose handling some FPUs configure differently).
const X_MAX: f32 = 80.0;

/// e^x for x clamped to [−80, 80]: x = k·ln2 + r with |r| ≤ ln2/2, e^r by its degree-6 Taylor
/// polynomial (truncation ≤ 1.2e-7 relative), times 2^k built from the exponent bits.
#[inline(always)]
pub(crate) fn exp(x: f32) -> f32 {
    // NaN compares false both ways and stays NaN through max/min: NaN in, NaN out.
    let x = x.clamp(-X_MAX, X_MAX);
    let kr = x * LOG2_E + ROUND;
    let k = kr - ROUND;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    // ROUND + k lies in [2²³, 2²⁴), where the ulp is 1, so its bit pattern is ROUND's plus k
    // (two's complement): integer-only, which vectorises. k ∈ [−116, 116], so the biased
    // exponent k + 127 lies in 11..=243: a normal power of two.
    let k_bits = kr.to_bits().wrapping_sub(ROUND.to_bits());
    let two_k = f32::from_bits(k_bits.wrapping_add(127) << 23);
    p * two_k
}

/// σ(x) = 1 / (1 + e^−x).
#[inline(always)]
pub(crate) fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

/// tanh(x) = 1 − 2 / (e^2x + 1); exact ±1 beyond |x| ≈ 9, absolute error ≲ 1e-7 near 0.
#[inline(always)]
pub(crate) fn tanh(x: f32) -> f32 {
    1.0 - 2.0 / (exp(2.0 * x) + 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Dense grid over [−lo, hi] plus the special points.
    fn grid(lo: f32, hi: f32) -> impl Iterator<Item = f32> {
        (0..=200_000).map(move |i| lo + (hi - lo) * i as f32 / 200_000.0)
    }

    #[test]
    fn exp_is_within_four_ulp_of_f64() {
        // Against f64's exp rounded to f32: Taylor truncation (1.2e-7 ≈ 1 ulp) plus Horner and
        // scaling roundings (≈ 2 ulp) bound the error by 4 ulp = 4 · 2⁻²³ relative.
        for x in grid(-80.0, 80.0) {
            let want = f64::from(x).exp();
            let got = f64::from(exp(x));
            let rel = (got - want).abs() / want;
            assert!(
                rel <= 4.0 * f64::from(f32::EPSILON),
                "x = {x}: {got} vs {want}"
            );
        }
        assert_eq!(exp(0.0), 1.0);
    }

    #[test]
    fn sigmoid_and_tanh_are_within_3e7_absolute_of_f64() {
        // Absolute error: both outputs are O(1) quantities fed into sums, where absolute error is
        // what propagates. The bound is exp's 4 ulp relative, shrunk by the derivative of
        // 1/(1+e) (≤ 1/4 for σ, ≤ 1/2·2 for tanh), plus one rounding of the quotient and the
        // difference: ≈ 3 ulp of 1.
        for x in grid(-100.0, 100.0) {
            let s = 1.0 / (1.0 + (-f64::from(x)).exp());
            assert!((f64::from(sigmoid(x)) - s).abs() <= 3e-7, "σ({x})");
            let t = f64::from(x).tanh();
            assert!((f64::from(tanh(x)) - t).abs() <= 3e-7, "tanh({x})");
        }
        // Beyond the clamp σ saturates at exactly 1 and at 1/(1 + e^80) ≈ e^−80 (normal, > 0).
        assert_eq!(sigmoid(200.0), 1.0);
        let rel = f64::from(sigmoid(-200.0)) / (-80.0f64).exp() - 1.0;
        assert!(rel.abs() <= 4.0 * f64::from(f32::EPSILON), "{rel}");
        assert_eq!((tanh(20.0), tanh(-20.0), tanh(0.0)), (1.0, -1.0, 0.0));
        assert!(sigmoid(f32::NAN).is_nan() && tanh(f32::NAN).is_nan());
    }

    #[test]
    fn saturation_is_monotone() {
        let mut prev = sigmoid(-100.0);
        for x in grid(-100.0, 100.0).skip(1) {
            let s = sigmoid(x);
            assert!(s >= prev, "σ not monotone at {x}");
            prev = s;
        }
    }
}
