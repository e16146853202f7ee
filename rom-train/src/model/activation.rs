//! Fast, branch-free `exp`, `tanh` and logistic sigmoid in f64: the host model's
//! nonlinearities, used by its layers in training, prediction and the decoder bound.
//!
//! Training spends most of its time in the LSTM's gate nonlinearities; glibc's `tanh`/`exp`
//! are correctly rounded but call-per-element and slow. These versions are accurate to a few
//! ulp (tests below compare them with `std` over the range that matters), contain no
//! branches, and auto-vectorise over slices.
//!
//! The embedded engine's f32 counterparts are in `rom-infer/src/activation.rs` (same
//! construction: Cody–Waite reduction and a Taylor polynomial, IEEE basic operations only);
//! the two agree to the f32 rounding the equivalence tests in `tests/` bound.

const LOG2E: f64 = std::f64::consts::LOG2_E;
// ln 2 split in a high part with trailing zero bits and a low correction (Cody–Waite), so
// `x − n·ln2` is exact for the |n| ≤ 1023 reached here.
const LN2_HI: f64 = 6.931_471_803_691_238e-1;
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
// 1.5·2^52: adding it rounds to an integer held in the low mantissa bits.
const ROUND: f64 = 6_755_399_441_055_744.0;

/// `e^x`, relative error below 1e-15 for |x| ≤ 700 (inputs are clamped to ±700).
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    let x = x.clamp(-700.0, 700.0);
    let t = x * LOG2E + ROUND;
    let n = t - ROUND;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    // Taylor series of e^r to degree 13 for |r| ≤ ln2/2: truncation ≤ 0.35^14/14! ≈ 5e-18.
    let mut p = 1.0 / 6_227_020_800.0;
    p = p * r + 1.0 / 479_001_600.0;
    p = p * r + 1.0 / 39_916_800.0;
    p = p * r + 1.0 / 3_628_800.0;
    p = p * r + 1.0 / 362_880.0;
    p = p * r + 1.0 / 40_320.0;
    p = p * r + 1.0 / 5_040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    let ni = (t.to_bits() as i64).wrapping_sub(ROUND.to_bits() as i64);
    p * f64::from_bits(((ni + 1023) as u64) << 52)
}

/// `tanh(x) = 1 − 2 / (e^{2x} + 1)`; absolute error below 1e-15.
#[inline(always)]
pub fn tanh(x: f64) -> f64 {
    1.0 - 2.0 / (exp(2.0 * x) + 1.0)
}

/// `σ(x) = 1 / (1 + e^{−x})`; absolute error below 1e-15.
#[inline(always)]
pub fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + exp(-x))
}

/// [`tanh`] in place over a slice.
pub fn tanh_slice(xs: &mut [f64]) {
    for x in xs {
        *x = tanh(*x);
    }
}

/// [`sigmoid`] in place over a slice.
pub fn sigmoid_slice(xs: &mut [f64]) {
    for x in xs {
        *x = sigmoid(*x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agree_with_std() {
        // Second implementation: the standard library (correctly rounded glibc).
        let mut x: f64 = -40.0;
        while x <= 40.0 {
            let e = x.exp();
            assert!((exp(x) - e).abs() <= 4e-16 * e, "exp({x})");
            assert!((tanh(x) - x.tanh()).abs() <= 1e-15, "tanh({x})");
            let s = 1.0 / (1.0 + (-x).exp());
            assert!((sigmoid(x) - s).abs() <= 1e-15, "sigmoid({x})");
            x += 0.001_37;
        }
        for x in [-700.0f64, -300.0, 300.0, 700.0] {
            assert!((exp(x) / x.exp() - 1.0).abs() < 1e-14, "exp({x})");
        }
        // Clamped at e^700: the true value underflows, ours is below 1e-300.
        assert!(sigmoid(-1e6) < 1e-300);
        assert_eq!(tanh(1e6), 1.0);
        assert_eq!(tanh(-1e6), -1.0);
    }
}
