//! The fixed-point engine: the step of docs/rom-math.md in integer arithmetic, for model files
//! of precision [`crate::Precision::Fixed16`] (16-bit weights) and [`crate::Precision::Fixed8`]
//! (8-bit weights). Only the forcing's entry and the displacements' exit use f32 (four and
//! `OUTPUT` values per step); everything between is integer, so host and target compute the
//! same bits with or without an FPU.
//!
//! Number formats (`Qn`: value = integer / 2ⁿ):
//! - activations i16 Q15: the scaled forcing divided by its range (`s / R`, saturated to
//!   [−1, 1)), the latent `z`, `h`, the decoder's hidden layer;
//! - weights i16 or i8 with one power-of-two exponent per row, `w = q · 2^e`; biases i32 in the
//!   accumulator's unit `2^(e − 15)`; accumulators i32, overflow excluded at load;
//! - gate and decoder pre-activations requantised to Q16 (i32) by a rounding shift, σ and tanh
//!   from the table of `activation` into Q15;
//! - the cell state i32 Q15, saturated to ±256 (its only unproven bound; a trained LSTM's cells
//!   stay within a few units);
//! - play operators (`play`) i16 Q15 in their input's unit: their channel's `s / R`, or with a
//!   play mix each operator's `u_o / R_o`, its input an i32 sum of Q15 mix weights times `s_q`.
//!
//! The writer folds the normalisations into the weights, so the integer step needs none: the
//! forcing columns of `w_ih` carry the range `R`, the latent columns `1 / latent_scale` (and
//! the bias `−w · latent_offset / latent_scale`), the head `latent_scale` (and the bias
//! `latent_offset`); `forcing_gain = 2¹⁵ / (forcing_scale · R)` and
//! `output_gain = 2^(e − 15) · output_scale` convert at the two ends. FORMAT.md gives the
//! layout and the exact arithmetic.

pub(crate) mod activation;
pub(crate) mod kernel;
pub(crate) mod play;
pub(crate) mod skip;

use activation::{sigmoid_q, tanh_q};
use kernel::{shr_round, QMatrix};

/// 1 in Q15.
pub(crate) const ONE_Q15: f32 = 32768.0;
/// 2⁻¹⁵, exact in f32.
const INV_Q15: f32 = 1.0 / 32768.0;
/// Saturation of the cell state in Q15: |c| ≤ 256.
pub(crate) const C_MAX: i32 = 256 << 15;

/// Largest play threshold in Q15 units: at 2¹⁶ the dead band spans every i16 input, so the
/// operator never moves; larger values would mean the same and are refused.
pub(crate) const PLAY_R_MAX: i32 = 1 << 16;

/// The integer parts of a validated fixed-point model file.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FixedWeights<'a> {
    /// Play thresholds `[forcing][play]` in the Q15 unit of the scaled forcing over its range
    /// (`round(r / R · 2¹⁵)`), each in `0..=PLAY_R_MAX`.
    pub play_thresholds: &'a [i32],
    /// Rest inputs of the play operators, the same unit, each an i16 value (empty without play).
    pub play_rest: &'a [i32],
    /// The play mix, `[forcing · play][forcing]` Q15 weights `round(w · R_k / R_o · 2¹⁵)`, each
    /// within ±[`play::MIX_MAX`] and every row within the accumulator bound; empty: operator
    /// `(c, j)` reads `s_q[c]`. With a mix the thresholds are in each operator's own unit
    /// `u_o / R_o` (FORMAT.md, "Play mix (version 5)").
    pub play_mix: &'a [i32],
    /// `2¹⁵ / (forcing_scale · R)` per forcing channel.
    pub forcing_gain: &'a [f32],
    /// `2^(e_dec2[r] − 15) · output_scale[r]` per output.
    pub output_gain: &'a [f32],
    /// LSTM input weights (forcing columns on `s / R`, latent columns on `z`).
    pub w_ih: QMatrix<'a>,
    /// LSTM recurrent weights, exponents `e_hh` (or `e_gate` where `e_hh` is empty).
    pub w_hh: QMatrix<'a>,
    /// Exponent of each gate row of `w_ih` (and of its bias), in −31..=−1.
    pub e_gate: &'a [i8],
    /// Exponent of each gate row of `w_hh`, in `−31..=e_gate[r]`; empty (files before
    /// version 4, or a writer's choice): `w_hh` shares `e_gate`.
    pub e_hh: &'a [i8],
    /// Gate biases, unit `2^(e_gate − 15)`.
    pub b: &'a [i32],
    /// Head with the latent scaling folded in: its output is `z` itself.
    pub w_head: QMatrix<'a>,
    /// Exponent of each head row, in −31..=0.
    pub e_head: &'a [i8],
    /// Head biases.
    pub b_head: &'a [i32],
    /// Decoder hidden layer.
    pub w_dec1: QMatrix<'a>,
    /// Exponent of each `dec1` row, in −31..=−1.
    pub e_dec1: &'a [i8],
    /// `dec1` biases.
    pub b_dec1: &'a [i32],
    /// Decoder output layer.
    pub w_dec2: QMatrix<'a>,
    /// Exponent of each `dec2` row (enters `output_gain`; the step does not need it).
    #[cfg(any(test, feature = "std"))]
    pub e_dec2: &'a [i8],
    /// `dec2` biases.
    pub b_dec2: &'a [i32],
}

/// An f32 in [−1, 1] (or any f32) to Q15: round half away from zero, saturated to i16; NaN
/// gives 0. `as i32` saturates and truncates towards zero identically on every target.
#[inline(always)]
pub(crate) fn to_q15(v: f32) -> i16 {
    let t = v * ONE_Q15;
    let r = if t >= 0.0 { t + 0.5 } else { t - 0.5 };
    (r as i32).clamp(-32768, 32767) as i16
}

/// A state value written by this engine (an exact multiple of 2⁻¹⁵) back to its integer.
#[inline(always)]
fn from_state(v: f32) -> i32 {
    (v * ONE_Q15) as i32
}

/// The mutable parts of a [`crate::State`] the step reads and writes.
pub(crate) struct StateMut<
    's,
    const FORCING: usize,
    const LATENT: usize,
    const HIDDEN: usize,
    const OUTPUT: usize,
    const PLAY: usize,
> {
    pub h: &'s mut [f32; HIDDEN],
    pub c: &'s mut [f32; HIDDEN],
    pub z: &'s mut [f32; LATENT],
    /// Play outputs as exact multiples of 2⁻¹⁵ (their Q15 integers, each an i16 value).
    pub play: &'s mut [[f32; PLAY]; FORCING],
    pub x: &'s mut [f32; OUTPUT],
}

/// One step: `forcing` (physical) in, `state` advanced; `forcing_offset` and `output_offset`
/// are the file's f32 vectors.
#[inline(never)]
pub(crate) fn step<
    const FORCING: usize,
    const LATENT: usize,
    const HIDDEN: usize,
    const DEC_HIDDEN: usize,
    const OUTPUT: usize,
    const PLAY: usize,
>(
    w: &FixedWeights<'_>,
    skip: Option<&crate::load::SkipView<'_>>,
    forcing_offset: &[f32],
    output_offset: &[f32],
    st: StateMut<'_, FORCING, LATENT, HIDDEN, OUTPUT, PLAY>,
    forcing: &[f32; FORCING],
) {
    let lstm_in = FORCING * (1 + PLAY) + LATENT;
    // 1. Inputs in Q15: the forcing through its gain; z and h from the state (exact).
    let mut s = [0i16; FORCING];
    for ((q, &fv), (&off, &gain)) in s
        .iter_mut()
        .zip(forcing)
        .zip(forcing_offset.iter().zip(w.forcing_gain))
    {
        let t = (fv - off) * gain;
        let r = if t >= 0.0 { t + 0.5 } else { t - 0.5 };
        *q = (r as i32).clamp(-32768, 32767) as i16;
    }
    // Play operators on s_q (or, with a mix, on each operator's own combination u_q of s_q),
    // exact integers: y stays between its previous value and u ± r, so within the i16 range
    // (the hull of the rest input and every input so far).
    let mut y = [[0i16; PLAY]; FORCING];
    if PLAY > 0 {
        if w.play_mix.is_empty() {
            let rows = w.play_thresholds.chunks_exact(PLAY);
            let states = st.play.iter_mut().zip(y.iter_mut());
            for (((yf, yq), &sq), rs) in states.zip(&s).zip(rows) {
                for ((yv, q), &r) in yf.iter_mut().zip(yq.iter_mut()).zip(rs) {
                    let v = play::clamp_play(from_state(*yv), i32::from(sq), r);
                    *q = v as i16;
                    *yv = v as f32 * INV_Q15;
                }
            }
        } else {
            let ops = st
                .play
                .as_flattened_mut()
                .iter_mut()
                .zip(y.as_flattened_mut());
            let rows = w.play_mix.chunks_exact(FORCING);
            for (((yv, q), m), &r) in ops.zip(rows).zip(w.play_thresholds) {
                let v = play::clamp_play(from_state(*yv), play::mix(m, &s), r);
                *q = v as i16;
                *yv = v as f32 * INV_Q15;
            }
        }
    }
    let mut z = [0i16; LATENT];
    for (q, &v) in z.iter_mut().zip(st.z.iter()) {
        *q = from_state(v).clamp(-32768, 32767) as i16;
    }
    let mut h = [0i16; HIDDEN];
    for (q, &v) in h.iter_mut().zip(st.h.iter()) {
        *q = from_state(v).clamp(-32768, 32767) as i16;
    }

    // 2.–3. In a block of their own, which ends the gate array's lifetime before the decoder's
    // arrays begin: LLVM then lays them over the same stack bytes.
    {
        // 2. Gate pre-activations: one i32 sum per row over [s; z] and h, then Q16.
        let mut gates = [[0i32; HIDDEN]; 4];
        let a = gates.as_flattened_mut();
        copy(a, w.b);
        if PLAY > 0 {
            w.w_ih.mul_acc(a, lstm_in, 0, &s);
            w.w_ih.mul_acc2(a, lstm_in, FORCING, y.as_flattened(), &z);
        } else {
            w.w_ih.mul_acc2(a, lstm_in, 0, &s, &z);
        }
        if w.e_hh.is_empty() {
            w.w_hh.mul_acc(a, HIDDEN, 0, &h);
            requantise(a, w.e_gate, 1);
        } else {
            // The input part (bias included) to the recurrent part's finer unit by an exact
            // left shift: the loader's bound covers the shifted sum, so nothing overflows.
            for ((v, &ei), &eh) in a.iter_mut().zip(w.e_gate).zip(w.e_hh) {
                *v <<= (i32::from(ei) - i32::from(eh)).clamp(0, 31) as u32;
            }
            w.w_hh.mul_acc(a, HIDDEN, 0, &h);
            requantise(a, w.e_hh, 1);
        }

        // 3. Gates and the cell update, per cell.
        let [ai, af, ag, ao] = &gates;
        let cells = st.c.iter_mut().zip(st.h.iter_mut()).zip(h.iter_mut());
        let gate_values = ai.iter().zip(af).zip(ag.iter().zip(ao));
        for (((c, hf), hq), ((&pi, &pf), (&pg, &po))) in cells.zip(gate_values) {
            let (i, f) = (i32::from(sigmoid_q(pi)), i32::from(sigmoid_q(pf)));
            let (g, o) = (i32::from(tanh_q(pg)), i32::from(sigmoid_q(po)));
            // f·c / 2¹⁵ without a 64-bit product: c = c_hi·2¹⁵ + c_lo, 0 ≤ c_lo < 2¹⁵, so
            // round(f·c / 2¹⁵) = f·c_hi + round(f·c_lo / 2¹⁵) exactly.
            let cq = from_state(*c).clamp(-C_MAX, C_MAX);
            let (c_hi, c_lo) = (cq >> 15, cq & 0x7fff);
            let fc = f * c_hi + ((f * c_lo + (1 << 14)) >> 15);
            let ig = (i * g + (1 << 14)) >> 15;
            let c_new = (fc + ig).clamp(-C_MAX, C_MAX);
            *c = c_new as f32 * INV_Q15;
            // tanh(c): c in Q15 is 2c in Q16.
            let t = i32::from(tanh_q(c_new * 2));
            let h_new = ((o * t + (1 << 14)) >> 15) as i16;
            *hq = h_new;
            *hf = f32::from(h_new) * INV_Q15;
        }
    }

    // 4.–5. Head: z directly (the latent scaling is folded in), clamped to Q15's [−1, 1).
    let mut zh = [0i32; LATENT];
    copy(&mut zh, w.b_head);
    w.w_head.mul_acc(&mut zh, HIDDEN, 0, &h);
    requantise(&mut zh, w.e_head, 0);
    skip::add(&mut zh, skip, &s, y.as_flattened());
    for ((q, zf), &v) in z.iter_mut().zip(st.z.iter_mut()).zip(&zh) {
        let v = v.clamp(-32768, 32767) as i16;
        *q = v;
        *zf = f32::from(v) * INV_Q15;
    }

    // 6. Decoder: d = tanh(w_dec1·z + b_dec1) in Q15, x = (w_dec2·d + b_dec2) through the gain.
    let mut d = [0i16; DEC_HIDDEN];
    {
        let mut d_acc = [0i32; DEC_HIDDEN];
        copy(&mut d_acc, w.b_dec1);
        w.w_dec1.mul_acc(&mut d_acc, LATENT, 0, &z);
        requantise(&mut d_acc, w.e_dec1, 1);
        for (q, &v) in d.iter_mut().zip(&d_acc) {
            *q = tanh_q(v);
        }
    }
    let mut x_acc = [0i32; OUTPUT];
    copy(&mut x_acc, w.b_dec2);
    w.w_dec2.mul_acc(&mut x_acc, DEC_HIDDEN, 0, &d);

    // 7. Physical output.
    let ends = w.output_gain.iter().zip(output_offset);
    for ((x, &acc), (&gain, &off)) in st.x.iter_mut().zip(&x_acc).zip(ends) {
        *x = acc as f32 * gain + off;
    }
}

/// From the accumulator's unit `2^(e − 15)` to Q15 (`extra` 0) or Q16 (`extra` 1):
/// `acc[r] ← round(acc[r] · 2^(e[r] + extra))`, a rounding right shift by `−(e[r] + extra)`,
/// which the loader has checked lies in 0..=31 (`shr_round` masks it to that range anyway, so
/// no file can make it panic).
#[inline(always)]
fn requantise(acc: &mut [i32], e: &[i8], extra: i32) {
    for (v, &e) in acc.iter_mut().zip(e) {
        *v = shr_round(*v, (-(i32::from(e) + extra)) as u32);
    }
}

/// The load-time checks of the gate rows: `e_hh` empty or one exponent per row in
/// `−31..=e_gate[r]` (`e_gate` itself checked by the caller), and the accumulator bound
/// `(Σ_k |q_ih[r][k]| · 2¹⁵ + |b[r]|) · 2^(e_gate[r] − e_hh[r]) + Σ_k |q_hh[r][k]| · 2¹⁵ ≤ 2³¹ − 1`
/// (the shift 0 without `e_hh`). Each partial sum of the step is bounded by one of its two
/// terms or by their sum, and every input is an i16 (|x| ≤ 2¹⁵), so no accumulator can wrap.
pub(crate) fn check_gates(
    w: &FixedWeights<'_>,
    lstm_in: usize,
    hidden: usize,
) -> Result<(), crate::error::Error> {
    use crate::error::Error;
    if !w.e_hh.is_empty() {
        if w.e_hh.len() != w.e_gate.len() {
            return Err(Error::BadLength {
                field: "w_hh",
                expected: w.e_gate.len(),
                found: w.e_hh.len(),
            });
        }
        let bad = w.e_hh.iter().zip(w.e_gate);
        if let Some(index) = bad.clone().position(|(&eh, &ei)| !(-31..=ei).contains(&eh)) {
            return Err(Error::OutOfRange {
                field: "w_hh",
                index,
            });
        }
    }
    let l1 = |m: &QMatrix<'_>, cols: usize, row: usize| -> u64 {
        (row * cols..(row + 1) * cols)
            .take_while(|&k| k < m.len())
            .map(|k| u64::from(m.get(k).unwrap_or(0).unsigned_abs()))
            .sum()
    };
    for (row, &bias) in w.b.iter().enumerate() {
        let shift = match (w.e_hh.get(row), w.e_gate.get(row)) {
            (Some(&eh), Some(&ei)) => (i32::from(ei) - i32::from(eh)).clamp(0, 31) as u32,
            _ => 0,
        };
        // At most 2¹⁶·2¹⁵·2³¹ for 2¹⁶ columns: saturating keeps the comparison exact.
        let ih = (l1(&w.w_ih, lstm_in, row) << 15) + u64::from(bias.unsigned_abs());
        let sum = ih
            .saturating_mul(1u64 << shift)
            .saturating_add(l1(&w.w_hh, hidden, row) << 15);
        if sum > i32::MAX as u64 {
            return Err(Error::AccumulatorOverflow {
                field: "gates",
                row,
            });
        }
    }
    Ok(())
}

#[inline(always)]
fn copy(out: &mut [i32], v: &[i32]) {
    for (o, x) in out.iter_mut().zip(v) {
        *o = *x;
    }
}
