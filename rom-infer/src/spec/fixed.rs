//! The fixed-point side of the writer and the host reader: folding the normalisations into the
//! weights, one power-of-two exponent per row chosen so that the accumulator cannot overflow,
//! and the way back (dequantised weights in the spec's units, and the raw integers).

use std::vec::Vec;

use super::ModelSpec;
use crate::error::Error;
use crate::fixed::FixedWeights;
use crate::format::{Dims, Precision};

/// Range of the scaled forcing `s = (u − forcing_offset) / forcing_scale` that [`crate::encode`]
/// assumes for fixed-point files: |s| ≤ 8, i.e. 8 standard deviations of the training data for
/// rom-train's standardising scalings. Larger values saturate; the resolution is 8 / 2¹⁵ =
/// 2.4e-4 standard deviations. [`crate::encode_with_forcing_range`] takes measured ranges instead.
pub const DEFAULT_FORCING_RANGE: f32 = 8.0;

/// Largest accumulator magnitude the loader accepts: `Σ_k |q[r][k]| · 2¹⁵ + |b[r]|`.
pub(crate) const ACC_LIMIT: u64 = i32::MAX as u64;

/// Everything the fixed-point engine reads, as integers: what the host reference of the integer
/// arithmetic (`tests/`) computes from, with the file's f32 vectors beside it.
///
/// Matrices are row-major `[out][in]`, weights widened to i32; exponents per row
/// (`w = q · 2^e`), biases in the accumulator's unit `2^(e − 15)`. See FORMAT.md.
#[derive(Debug, Clone, PartialEq)]
pub struct FixedSpec {
    /// Weight width of the file ([`Precision::Fixed16`] or [`Precision::Fixed8`]).
    pub precision: Precision,
    /// Layer sizes.
    pub dims: Dims,
    /// As in the file (N, N·m).
    pub forcing_offset: Vec<f32>,
    /// `2¹⁵ / (forcing_scale · R)` per channel.
    pub forcing_gain: Vec<f32>,
    /// As in the file.
    pub latent_offset: Vec<f32>,
    /// As in the file.
    pub latent_scale: Vec<f32>,
    /// As in the file (m).
    pub output_offset: Vec<f32>,
    /// `2^(e_dec2 − 15) · output_scale` per output.
    pub output_gain: Vec<f32>,
    /// As in the file.
    pub z_init: Vec<f32>,
    /// Play operators per forcing channel (0: none).
    pub play: usize,
    /// `[forcing][play]` thresholds, Q15 units of `s / R`.
    pub play_thresholds: Vec<i32>,
    /// `[forcing]` rest inputs of the play operators, Q15 units of `s / R` (empty without play).
    pub play_rest: Vec<i32>,
    /// `[forcing · play][forcing]` Q15 mix weights `round(w · R_k / R_o · 2¹⁵)` (empty: no
    /// mix); with a mix the thresholds are in Q15 units of each operator's `u_o / R_o`.
    pub play_mix: Vec<i32>,
    /// `[4·hidden][forcing · (1 + play) + latent]`.
    pub w_ih: Vec<i32>,
    /// `[4·hidden][hidden]`.
    pub w_hh: Vec<i32>,
    /// `[4·hidden]`: the exponents of `w_ih` and the biases (and of `w_hh` if `e_hh` is empty).
    pub e_gate: Vec<i8>,
    /// `[4·hidden]` exponents of `w_hh`, each `≤ e_gate[r]`, or empty (shared with `w_ih`).
    pub e_hh: Vec<i8>,
    /// `[4·hidden]`.
    pub b: Vec<i32>,
    /// `[latent][hidden]`.
    pub w_head: Vec<i32>,
    /// `[latent]`.
    pub e_head: Vec<i8>,
    /// `[latent]`.
    pub b_head: Vec<i32>,
    /// `[dec_hidden][latent]`.
    pub w_dec1: Vec<i32>,
    /// `[dec_hidden]`.
    pub e_dec1: Vec<i8>,
    /// `[dec_hidden]`.
    pub b_dec1: Vec<i32>,
    /// `[output][dec_hidden]`.
    pub w_dec2: Vec<i32>,
    /// `[output]`.
    pub e_dec2: Vec<i8>,
    /// `[output]`.
    pub b_dec2: Vec<i32>,
}

/// One quantised layer: weights, row exponents, biases.
pub(super) struct QLayer {
    pub q: Vec<i32>,
    pub e: Vec<i8>,
    pub b: Vec<i32>,
}

/// The fixed-point contents of a file, ready for the wire.
pub(super) struct FixedParts {
    pub forcing_gain: Vec<f32>,
    /// Play thresholds in Q15 units of each operator's input over its range (`s_c / R_c`, or
    /// `u_o / R_o` with a mix), rest inputs in Q15 units of `s / R`.
    pub play_thresholds: Vec<i32>,
    pub play_rest: Vec<i32>,
    /// Q15 mix weights `[operator][forcing]` (empty without a mix).
    pub play_mix: Vec<i32>,
    /// The range of every entry of the LSTM's forcing input `[s ; y]`: `R_j` for the scaled
    /// forcing, then each operator's `R_o` (its channel's `R_c` without a mix): what the
    /// latent skip's factors are folded with.
    pub input_ranges: Vec<f64>,
    pub output_gain: Vec<f32>,
    /// Gate rows over `[w_ih | w_hh]`, `forcing · (1 + play) + latent + hidden` columns; the
    /// `w_ih` part and the bias in exponent `gates.e`, the `w_hh` part in `e_hh`.
    pub gates: QLayer,
    /// Exponent of each gate row of `w_hh`, `≤ gates.e[r]`; empty if every one equals `gates.e`.
    pub e_hh: Vec<i8>,
    pub head: QLayer,
    pub dec1: QLayer,
    pub dec2: QLayer,
}

/// Exponent range of rows whose accumulator is shifted into Q16 (gates, `dec1`), into Q15
/// (head), or converted to f32 (`dec2`).
const E_Q16: (i32, i32) = (-31, -1);
const E_Q15: (i32, i32) = (-31, 0);
const E_F32: (i32, i32) = (-128, 127);

/// `round(x)`, halves away from zero.
fn round_half_away(x: f64) -> f64 {
    if x >= 0.0 {
        (x + 0.5).floor()
    } else {
        -((-x + 0.5).floor())
    }
}

/// Quantises one row `w` (with bias `b`) to integers of magnitude ≤ `qmax`: the smallest
/// exponent `e ≥ lo` with every `|round(w / 2^e)| ≤ qmax` and
/// `Σ |q| · 2¹⁵ + |round(b / 2^(e − 15))| ≤ 2³¹ − 1`. `Err` if that exponent exceeds `hi`.
fn quantise_row(
    field: &'static str,
    w: &[f64],
    b: f64,
    qmax: i32,
    (lo, hi): (i32, i32),
) -> Result<(i8, Vec<i32>, i32), Error> {
    let m = w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut e = if m > 0.0 {
        (m / f64::from(qmax)).log2().ceil() as i32
    } else {
        lo
    }
    .max(lo);
    // A few steps at most: each one halves every |q| and |b_q|.
    while e <= hi {
        let step = 2f64.powi(e);
        let q: Vec<f64> = w.iter().map(|v| round_half_away(v / step)).collect();
        let bq = round_half_away(b / (step / 32768.0));
        let bound = q.iter().map(|v| v.abs()).sum::<f64>() * 32768.0 + bq.abs();
        if q.iter().all(|v| v.abs() <= f64::from(qmax)) && bound <= ACC_LIMIT as f64 {
            let e8 = i8::try_from(e).map_err(|_| Error::Encode("row exponent outside i8"))?;
            return Ok((e8, q.iter().map(|&v| v as i32).collect(), bq as i32));
        }
        e += 1;
    }
    Err(Error::Encode(field))
}

/// The finest exponent `e_hh ≤ e` (and ≥ −31) for the recurrent part `w` of a gate row whose
/// input part and bias `q[..ni]`, `bias` were quantised with `e`: every
/// `|round(w / 2^e_hh)| ≤ qmax` and the shifted bound
/// `(Σ |q_ih| · 2¹⁵ + |bias|) · 2^(e − e_hh) + Σ |q_hh| · 2¹⁵ ≤ 2³¹ − 1` (FORMAT.md). Writes the
/// recurrent integers into `q[ni..]`. At `e_hh = e` this is the shared exponent's row, which
/// `quantise_row` has already made fit, so a choice always exists.
fn recurrent_exponent(w: &[f64], q: &mut [i32], ni: usize, e: i8, bias: i32, qmax: i32) -> i8 {
    let (q_ih, q_hh) = q.split_at_mut(ni.min(q.len()));
    let ih = q_ih
        .iter()
        .map(|v| f64::from(v.unsigned_abs()))
        .sum::<f64>()
        * 32768.0
        + f64::from(bias.unsigned_abs());
    let m = w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let e = i32::from(e);
    let start = if m > 0.0 {
        (m / f64::from(qmax)).log2().ceil() as i32
    } else {
        e
    }
    .clamp(E_Q16.0, e);
    for eh in start..e {
        let step = 2f64.powi(eh);
        let qh: Vec<f64> = w.iter().map(|v| round_half_away(v / step)).collect();
        let bound = ih * 2f64.powi(e - eh) + qh.iter().map(|v| v.abs()).sum::<f64>() * 32768.0;
        if qh.iter().all(|v| v.abs() <= f64::from(qmax)) && bound <= ACC_LIMIT as f64 {
            for (o, v) in q_hh.iter_mut().zip(&qh) {
                *o = *v as i32;
            }
            return eh as i8;
        }
    }
    e as i8
}

fn layer(
    field: &'static str,
    rows: impl Iterator<Item = (Vec<f64>, f64)>,
    qmax: i32,
    range: (i32, i32),
) -> Result<QLayer, Error> {
    let mut out = QLayer {
        q: Vec::new(),
        e: Vec::new(),
        b: Vec::new(),
    };
    for (w, b) in rows {
        let (e, q, bq) = quantise_row(field, &w, b, qmax, range)?;
        out.q.extend(q);
        out.e.push(e);
        out.b.push(bq);
    }
    Ok(out)
}

/// The play mix in Q15 (FORMAT.md, "Play mix (version 5)"): `m_q[o][k] = round(w[o][k] · R_k /
/// R_o · 2¹⁵)` with `op_ranges` from [`operator_ranges`], each within ±2¹⁵ since
/// `|w · R_k| ≤ R_o` (an all-zero row stays zeros). `mix` is `[operator][forcing]`, finite
/// (checked by the caller).
pub(super) fn quantise_mix(
    mix: &[f32],
    forcing: usize,
    range: &dyn Fn(usize) -> f64,
    op_ranges: &[f64],
) -> Vec<i32> {
    let one = f64::from(crate::fixed::play::MIX_MAX);
    mix.chunks(forcing.max(1))
        .zip(op_ranges)
        .flat_map(|(row, &r_o)| {
            row.iter().enumerate().map(move |(k, w)| {
                round_half_away(f64::from(*w) * range(k) / r_o * one).clamp(-one, one) as i32
            })
        })
        .collect()
}

/// Each play operator's range `R_o`, the unit of its Q15 output, as the writer folds with it:
/// without a mix its channel's `R_c` (operator `o` belongs to channel `o / play`); with one
/// `R_o = Σ_k |w[o][k]| · R_k` from the spec's mix `[operator][forcing]`, or 1 for an all-zero
/// row (an operator whose input is always 0 has no scale; any positive unit describes it).
pub(super) fn operator_ranges(
    mix: Option<&[f32]>,
    forcing: usize,
    play: usize,
    range: &dyn Fn(usize) -> f64,
) -> Vec<f64> {
    match mix {
        None => (0..forcing * play)
            .map(|o| range(o / play.max(1)))
            .collect(),
        Some(mix) => mix
            .chunks(forcing.max(1))
            .map(|row| {
                let r: f64 = row
                    .iter()
                    .enumerate()
                    .map(|(k, w)| f64::from(*w).abs() * range(k))
                    .sum();
                if r > 0.0 {
                    r
                } else {
                    1.0
                }
            })
            .collect(),
    }
}

/// The operator ranges a reader of a fixed-point file unfolds with: each channel's `R_c`
/// without a mix; with one, 1 for every operator. A file does not keep the writer's `R_o`, and
/// needs not: scaling row `o` of the mix and threshold `o` by `α`, column `o` of `w_ih` by
/// `1 / α` and each skip term by `1 / α` per factor `o` is the same model, so [`unfold`] gives
/// each mixed operator in the engine's own unit `u_o / R_o`.
pub(super) fn file_operator_ranges(
    mix_q: &[i32],
    forcing: usize,
    play: usize,
    range: &dyn Fn(usize) -> f64,
) -> Vec<f64> {
    if mix_q.is_empty() {
        operator_ranges(None, forcing, play, range)
    } else {
        vec![1.0; forcing * play]
    }
}

/// Folds and quantises `spec` for the fixed-point engine (`spec` already length-checked).
pub(super) fn quantise(
    spec: &ModelSpec,
    precision: Precision,
    forcing_range: &[f32],
) -> Result<FixedParts, Error> {
    let qmax = match precision {
        Precision::Fixed8 => 127,
        _ => 32767,
    };
    let [f, l, h, d, o] = spec.dims.usizes().map(|(_, v)| v);
    if forcing_range.len() != f {
        return Err(Error::BadLength {
            field: "forcing_range",
            expected: f,
            found: forcing_range.len(),
        });
    }
    for (index, r) in forcing_range.iter().enumerate() {
        if !r.is_finite() {
            return Err(Error::NonFinite {
                field: "forcing_range",
                index,
            });
        }
        if *r <= 0.0 {
            return Err(Error::NonPositiveScale {
                field: "forcing_range",
                index,
            });
        }
    }
    let g = |v: &[f32], i: usize| v.get(i).map_or(0.0, |&x| f64::from(x));
    let range = |j: usize| g(forcing_range, j);
    let np = spec.play_count();
    let ni = spec.lstm_inputs();
    let mix = spec.play.as_ref().and_then(|p| p.mix.as_deref());
    let op_ranges = operator_ranges(mix, f, np, &range);
    let play_mix = mix.map_or_else(Vec::new, |m| quantise_mix(m, f, &range, &op_ranges));
    let op_range = |o: usize| op_ranges.get(o).copied().unwrap_or(1.0);
    let gates = (0..4 * h).map(|r| {
        let mut w = Vec::with_capacity(ni + h);
        let mut b = g(&spec.b, r);
        for j in 0..f {
            w.push(g(&spec.w_ih, r * ni + j) * range(j));
        }
        // Play output o is in the unit of its input over its range: s_c / R_c, like the
        // forcing column c, or with a mix u_o / R_o.
        for o in 0..f * np {
            w.push(g(&spec.w_ih, r * ni + f + o) * op_range(o));
        }
        for j in 0..l {
            let wf = g(&spec.w_ih, r * ni + f * (1 + np) + j) / g(&spec.latent_scale, j);
            b -= wf * g(&spec.latent_offset, j);
            w.push(wf);
        }
        w.extend((0..h).map(|k| g(&spec.w_hh, r * h + k)));
        (w, b)
    });
    let gate_rows: Vec<(Vec<f64>, f64)> = gates.collect();
    let mut gates = layer(
        "w_ih/w_hh: weights too large for the fixed-point format",
        gate_rows.iter().cloned(),
        qmax,
        E_Q16,
    )?;
    let mut e_hh = Vec::with_capacity(4 * h);
    for (r, (w, _)) in gate_rows.iter().enumerate() {
        let q = gates
            .q
            .get_mut(r * (ni + h)..(r + 1) * (ni + h))
            .unwrap_or_default();
        let e = gates.e.get(r).copied().unwrap_or(0);
        let bias = gates.b.get(r).copied().unwrap_or(0);
        e_hh.push(recurrent_exponent(
            w.get(ni..).unwrap_or_default(),
            q,
            ni,
            e,
            bias,
            qmax,
        ));
    }
    // No row gained (typical with 16-bit weights, whose bound leaves no room for a shift): the
    // shared form, which the engine runs without the shift loop.
    if e_hh == gates.e {
        e_hh.clear();
    }
    let head = (0..l).map(|r| {
        let ls = g(&spec.latent_scale, r);
        let w = (0..h).map(|k| g(&spec.w_head, r * h + k) * ls).collect();
        (w, g(&spec.b_head, r) * ls + g(&spec.latent_offset, r))
    });
    let head = layer(
        "w_head: weights too large for the fixed-point format",
        head,
        qmax,
        E_Q15,
    )?;
    let dense = |w: &[f32], b: &[f32], rows: usize, cols: usize| {
        (0..rows)
            .map(|r| ((0..cols).map(|k| g(w, r * cols + k)).collect(), g(b, r)))
            .collect::<Vec<_>>()
    };
    let dec1 = layer(
        "w_dec1: weights too large for the fixed-point format",
        dense(&spec.w_dec1, &spec.b_dec1, d, l).into_iter(),
        qmax,
        E_Q16,
    )?;
    let dec2 = layer(
        "w_dec2: weights too large for the fixed-point format",
        dense(&spec.w_dec2, &spec.b_dec2, o, d).into_iter(),
        qmax,
        E_F32,
    )?;
    let forcing_gain = (0..f)
        .map(|j| (32768.0 / (g(&spec.forcing_scale, j) * range(j))) as f32)
        .collect();
    // Thresholds in the unit of each operator's input (s_c / R_c, or u_o / R_o with a mix) and
    // rest inputs in the unit of s_q: round(v / R · 2¹⁵), saturated where the engine's own
    // ranges end (a threshold of 2¹⁶ already never moves).
    let (mut play_thresholds, mut play_rest) = (Vec::new(), Vec::new());
    if let Some(p) = &spec.play {
        for o in 0..f * np {
            let v = round_half_away(g(&p.thresholds, o) / op_range(o) * 32768.0);
            play_thresholds.push(v.clamp(0.0, f64::from(crate::fixed::PLAY_R_MAX)) as i32);
        }
        for c in 0..f {
            let v = round_half_away(g(&p.rest, c) / range(c) * 32768.0);
            play_rest.push(v.clamp(-32768.0, 32767.0) as i32);
        }
    }
    let input_ranges = (0..f).map(range).chain(op_ranges.iter().copied()).collect();
    let output_gain = dec2
        .e
        .iter()
        .enumerate()
        .map(|(r, &e)| (2f64.powi(i32::from(e) - 15) * g(&spec.output_scale, r)) as f32)
        .collect();
    Ok(FixedParts {
        forcing_gain,
        play_thresholds,
        play_rest,
        play_mix,
        input_ranges,
        output_gain,
        gates,
        e_hh,
        head,
        dec1,
        dec2,
    })
}

/// The raw integers of a validated fixed-point file.
pub(super) fn raw(
    precision: Precision,
    dims: Dims,
    play: usize,
    vectors: [&[f32]; 6],
    w: &FixedWeights<'_>,
) -> FixedSpec {
    let q = |m: &crate::fixed::kernel::QMatrix<'_>| -> Vec<i32> {
        (0..m.len()).filter_map(|i| m.get(i)).collect()
    };
    let [forcing_offset, latent_offset, latent_scale, output_offset, z_init, _] = vectors;
    FixedSpec {
        precision,
        dims,
        forcing_offset: forcing_offset.to_vec(),
        forcing_gain: w.forcing_gain.to_vec(),
        latent_offset: latent_offset.to_vec(),
        latent_scale: latent_scale.to_vec(),
        output_offset: output_offset.to_vec(),
        output_gain: w.output_gain.to_vec(),
        z_init: z_init.to_vec(),
        play,
        play_thresholds: w.play_thresholds.to_vec(),
        play_rest: w.play_rest.to_vec(),
        play_mix: w.play_mix.to_vec(),
        w_ih: q(&w.w_ih),
        w_hh: q(&w.w_hh),
        e_gate: w.e_gate.to_vec(),
        e_hh: w.e_hh.to_vec(),
        b: w.b.to_vec(),
        w_head: q(&w.w_head),
        e_head: w.e_head.to_vec(),
        b_head: w.b_head.to_vec(),
        w_dec1: q(&w.w_dec1),
        e_dec1: w.e_dec1.to_vec(),
        b_dec1: w.b_dec1.to_vec(),
        w_dec2: q(&w.w_dec2),
        e_dec2: w.e_dec2.to_vec(),
        b_dec2: w.b_dec2.to_vec(),
    }
}

/// The weights a fixed-point file computes with, unfolded back into the spec's units
/// (docs/rom-math.md): what [`crate::decode`] returns for such a file (the play mix last,
/// empty without one: `w[o][k] = m_q[o][k] / (2¹⁵ · R_k)`, each mixed operator in the engine's
/// unit `u_o / R_o`, see [`file_operator_ranges`]).
pub(super) fn unfold(raw: &FixedSpec, forcing_scale: &[f32]) -> [Vec<f32>; 12] {
    let [f, l, h, d, o] = raw.dims.usizes().map(|(_, v)| v);
    let np = raw.play;
    let ni = f * (1 + np) + l;
    let g = |v: &[f32], i: usize| v.get(i).map_or(0.0, |&x| f64::from(x));
    let qi = |v: &[i32], i: usize| v.get(i).map_or(0.0, |&x| f64::from(x));
    let p2 = |e: &[i8], r: usize| 2f64.powi(e.get(r).map_or(0, |&x| i32::from(x)));
    let range = |j: usize| 32768.0 / (g(forcing_scale, j) * g(&raw.forcing_gain, j));
    let op_ranges = file_operator_ranges(&raw.play_mix, f, np, &range);
    let op_range = |o: usize| op_ranges.get(o).copied().unwrap_or(1.0);
    let (mut w_ih, mut w_hh, mut b) = (Vec::new(), Vec::new(), Vec::new());
    for r in 0..4 * h {
        let step = p2(&raw.e_gate, r);
        let mut bias = qi(&raw.b, r) * step / 32768.0;
        for j in 0..f {
            // R = 2¹⁵ / (forcing_scale · gain): the folded column is w · R.
            w_ih.push((qi(&raw.w_ih, r * ni + j) * step / range(j)) as f32);
        }
        for o in 0..f * np {
            w_ih.push((qi(&raw.w_ih, r * ni + f + o) * step / op_range(o)) as f32);
        }
        for j in 0..l {
            let wf = qi(&raw.w_ih, r * ni + f * (1 + np) + j) * step;
            bias += wf * g(&raw.latent_offset, j);
            w_ih.push((wf * g(&raw.latent_scale, j)) as f32);
        }
        let step_hh = if raw.e_hh.is_empty() {
            step
        } else {
            p2(&raw.e_hh, r)
        };
        w_hh.extend((0..h).map(|k| (qi(&raw.w_hh, r * h + k) * step_hh) as f32));
        b.push(bias as f32);
    }
    let (mut w_head, mut b_head) = (Vec::new(), Vec::new());
    for r in 0..l {
        let (step, ls) = (p2(&raw.e_head, r), g(&raw.latent_scale, r));
        w_head.extend((0..h).map(|k| (qi(&raw.w_head, r * h + k) * step / ls) as f32));
        let bias = qi(&raw.b_head, r) * step / 32768.0;
        b_head.push(((bias - g(&raw.latent_offset, r)) / ls) as f32);
    }
    let dense = |w: &[i32], e: &[i8], bq: &[i32], rows: usize, cols: usize| {
        let mut wv = Vec::with_capacity(rows * cols);
        let mut bv = Vec::with_capacity(rows);
        for r in 0..rows {
            let step = p2(e, r);
            wv.extend((0..cols).map(|k| (qi(w, r * cols + k) * step) as f32));
            bv.push((qi(bq, r) * step / 32768.0) as f32);
        }
        (wv, bv)
    };
    let (w_dec1, b_dec1) = dense(&raw.w_dec1, &raw.e_dec1, &raw.b_dec1, d, l);
    let (w_dec2, b_dec2) = dense(&raw.w_dec2, &raw.e_dec2, &raw.b_dec2, o, d);
    // Play thresholds and rest inputs back in scaled units: v_q · R / 2¹⁵ (thresholds in
    // their operator's unit), the mix m_q · R_o / (2¹⁵ · R_k) with R_o = 1.
    let thresholds = (0..f * np)
        .map(|i| (qi(&raw.play_thresholds, i) * op_range(i) / 32768.0) as f32)
        .collect();
    let rest = (0..raw.play_rest.len())
        .map(|c| (qi(&raw.play_rest, c) * range(c) / 32768.0) as f32)
        .collect();
    let mix = (0..raw.play_mix.len())
        .map(|i| {
            let (o, k) = (i / f.max(1), i % f.max(1));
            (qi(&raw.play_mix, i) * op_range(o) / (32768.0 * range(k))) as f32
        })
        .collect();
    [
        w_ih, w_hh, b, w_head, b_head, w_dec1, b_dec1, w_dec2, b_dec2, thresholds, rest, mix,
    ]
}
