//! The latent skip on the host side: its wire form (factor indices, weights in every
//! precision), its fixed-point folding into the head rows, and the way back for `decode`.
//!
//! Fixed point (FORMAT.md, "Latent skip (version 4)"): the engine's terms are products of its
//! Q15 inputs `s_q ≈ 2¹⁵ · s / R` (play outputs in their channel's unit), so a term of factors
//! `q₁ q₂ q₃` is `m / (R_{q₁} R_{q₂} R_{q₃})` in Q15. Head row `l` computes
//! `z = latent_scale_l · ẑ + latent_offset_l`, so the folded skip weight is
//! `latent_scale_l · w[l][t] · Π R`; it is quantised with the row's head weights, one exponent
//! for the whole row, so the accumulator bound the writer enforces covers both.

use std::vec::Vec;

use super::fixed::{layer, QLayer, E_Q15};
use super::{ModelSpec, SkipSpec};
use crate::error::Error;
use crate::format::{SKIP_FACTORS, SKIP_NO_FACTOR};
use crate::load::{SkipView, SkipWeights};

/// `T × 3` u16 LE indices, [`SKIP_NO_FACTOR`] after each term's factors (lengths and indices
/// checked by `ModelSpec::check_lengths`).
pub(super) fn factor_bytes(skip: &SkipSpec) -> Vec<u8> {
    let mut out = Vec::with_capacity(2 * SKIP_FACTORS * skip.terms());
    for f in &skip.factors {
        for i in 0..SKIP_FACTORS {
            let q = f.get(i).map_or(SKIP_NO_FACTOR, |&q| {
                u16::try_from(q).unwrap_or(SKIP_NO_FACTOR)
            });
            out.extend_from_slice(&q.to_le_bytes());
        }
    }
    out
}

/// The factor lists back from the wire's `T × 3` indices.
pub(super) fn factors_from(view: &SkipView<'_>) -> Vec<Vec<usize>> {
    view.factors
        .chunks_exact(SKIP_FACTORS)
        .map(|t| {
            t.iter()
                .take_while(|&&q| q != SKIP_NO_FACTOR)
                .map(|&q| usize::from(q))
                .collect()
        })
        .collect()
}

/// `Π R` over a term's factors: the scaled forcing's range of each factor's channel (play
/// output `j` belongs to channel `j / play`).
fn range_product(
    factors: &[usize],
    forcing: usize,
    play: usize,
    range: &dyn Fn(usize) -> f64,
) -> f64 {
    factors
        .iter()
        .map(|&q| {
            let c = if q < forcing {
                q
            } else {
                (q - forcing) / play.max(1)
            };
            range(c)
        })
        .product()
}

/// The fixed-point head with the skip's folded weights appended to each row: the head layer
/// (weights `[latent][hidden]`, exponents, biases) and the skip's integers `[latent][terms]`,
/// sharing the exponents.
pub(super) fn quantise_head(
    spec: &ModelSpec,
    skip: &SkipSpec,
    qmax: i32,
    forcing_range: &[f32],
) -> Result<(QLayer, Vec<i32>), Error> {
    let [f, l, h, _, _] = spec.dims.usizes().map(|(_, v)| v);
    let t = skip.terms();
    let np = spec.play_count();
    let g = |v: &[f32], i: usize| v.get(i).map_or(0.0, |&x| f64::from(x));
    let range = |c: usize| g(forcing_range, c);
    let fold: Vec<f64> = skip
        .factors
        .iter()
        .map(|fs| range_product(fs, f, np, &range))
        .collect();
    let rows = (0..l).map(|r| {
        let ls = g(&spec.latent_scale, r);
        let mut w: Vec<f64> = (0..h).map(|k| g(&spec.w_head, r * h + k) * ls).collect();
        w.extend(
            fold.iter()
                .enumerate()
                .map(|(k, fk)| g(&skip.w, r * t + k) * ls * fk),
        );
        (w, g(&spec.b_head, r) * ls + g(&spec.latent_offset, r))
    });
    let both = layer(
        "w_head/w_skip: weights too large for the fixed-point format",
        rows,
        qmax,
        E_Q15,
    )?;
    let (mut head, mut w_skip) = (Vec::with_capacity(l * h), Vec::with_capacity(l * t));
    for row in both.q.chunks(h + t) {
        let (a, b) = row.split_at(h.min(row.len()));
        head.extend_from_slice(a);
        w_skip.extend_from_slice(b);
    }
    Ok((
        QLayer {
            q: head,
            e: both.e,
            b: both.b,
        },
        w_skip,
    ))
}

/// What unfolding a fixed-point file's skip needs: the head rows' exponents, then the
/// file's `latent_scale`, `forcing_scale` and `forcing_gain`.
pub(super) type FixedUnfold<'a> = (&'a [i8], &'a [f32], &'a [f32], &'a [f32]);

/// The skip weights a file computes with, in the spec's units (normalised latent per term):
/// f32 as stored, int8 `scale · q`, fixed point `q · 2^e_head / (latent_scale · Π R)` with
/// `R = 2¹⁵ / (forcing_scale · forcing_gain)`.
pub(super) fn weights_from(
    view: &SkipView<'_>,
    latent: usize,
    forcing: usize,
    play: usize,
    fixed: Option<FixedUnfold<'_>>,
) -> Vec<f32> {
    let t = view.terms;
    match (view.w, fixed) {
        (SkipWeights::Float(m), _) => m.dequantised(t),
        (SkipWeights::Fixed(q), Some((e_head, latent_scale, forcing_scale, forcing_gain))) => {
            let g = |v: &[f32], i: usize| v.get(i).map_or(0.0, |&x| f64::from(x));
            let range = |c: usize| 32768.0 / (g(forcing_scale, c) * g(forcing_gain, c));
            let factors = factors_from(view);
            let mut w = Vec::with_capacity(latent * t);
            for r in 0..latent {
                let step = 2f64.powi(e_head.get(r).map_or(0, |&e| i32::from(e)));
                let ls = g(latent_scale, r);
                for (k, fs) in factors.iter().enumerate() {
                    let qv = q.get(r * t + k).map_or(0.0, f64::from);
                    w.push((qv * step / (ls * range_product(fs, forcing, play, &range))) as f32);
                }
            }
            w
        }
        (SkipWeights::Fixed(_), None) => Vec::new(),
    }
}
