//! The host-side reader: [`decode`] reads any valid model file, whatever its dimensions, into an
//! owned [`ModelSpec`].

use std::string::String;

use std::vec::Vec;

use super::fixed::{file_operator_ranges, raw, unfold, FixedSpec};
use super::{skip, EnvelopeSpec, InertiaSpec, ModelSpec, PlaySpec, SkipSpec};
use crate::error::Error;
use crate::format::Precision;
use crate::load::{parse, Parsed, Weights};

/// Runs `f` on `bytes` at a 4-byte-aligned address (copying them if they are not).
fn aligned<T>(bytes: &[u8], f: impl FnOnce(&[u8]) -> Result<T, Error>) -> Result<T, Error> {
    if (bytes.as_ptr() as usize) % 4 == 0 {
        return f(bytes);
    }
    // Host convenience: copy a misaligned buffer into an aligned one.
    let mut words = vec![0u32; bytes.len().div_ceil(4)];
    let buf: &mut [u8] = bytemuck::cast_slice_mut(&mut words);
    let buf = buf
        .get_mut(..bytes.len())
        .ok_or(Error::Misaligned { field: "file" })?;
    buf.copy_from_slice(bytes);
    f(buf)
}

/// The raw integers of a fixed-point file's latent skip: each term's factor indices into the
/// engine's Q15 forcing input `[s_q ; y_q]`, the `[latent][terms]` i32 weights and one
/// exponent per row.
#[derive(Debug, Clone, PartialEq)]
pub struct FixedSkip {
    /// Factor indices of each term (at most three; none: the constant).
    pub factors: Vec<Vec<usize>>,
    /// `[latent][terms]`, row-major.
    pub w: Vec<i32>,
    /// `[latent]` exponents (−31..=0): row l's sum `>>ᵣ −e[l]` is its Q15 contribution.
    pub e: Vec<i8>,
}

/// The fixed-point file's latent skip as integers (`None` without a skip); any valid file of
/// another precision gives [`Error::Decode`].
pub fn decode_fixed_skip(bytes: &[u8]) -> Result<Option<FixedSkip>, Error> {
    aligned(bytes, |bytes| {
        let p = parse(bytes, None)?;
        if !p.precision.is_fixed() {
            return Err(Error::Decode("not a fixed-point model file"));
        }
        Ok(p.skip.map(|view| {
            let (w, e) = match view.w {
                crate::load::SkipWeights::Fixed { w, e } => (w.to_vec(), e.to_vec()),
                crate::load::SkipWeights::Float(_) => (Vec::new(), Vec::new()),
            };
            FixedSkip {
                factors: skip::factors_from(&view),
                w,
                e,
            }
        }))
    })
}

/// Reads any valid file (format v1 to v6), whatever its dimensions, into an owned spec; int8
/// weights come back dequantised as `scale[r] · q[r][k]` (so
/// `decode(encode(s, Int8)) == s.quantised()`), fixed-point weights as `q · 2^e` with the
/// folded scalings taken out again (the weights the integer engine computes with, in the spec's
/// units, rounded to f32). For host tools and for comparing a model against a host reference.
pub fn decode(bytes: &[u8]) -> Result<(ModelSpec, Precision), Error> {
    aligned(bytes, decode_aligned)
}

/// The raw integers of a fixed-point file (precision [`Precision::Fixed16`] or
/// [`Precision::Fixed8`]): what a second implementation of the integer arithmetic computes
/// from. Any other valid file gives [`Error::Decode`].
pub fn decode_fixed(bytes: &[u8]) -> Result<FixedSpec, Error> {
    aligned(bytes, |bytes| {
        let p = parse(bytes, None)?;
        match p.weights {
            Weights::Fixed(w) => Ok(raw(
                p.precision,
                p.dims,
                p.play,
                [
                    p.forcing_offset,
                    p.latent_offset,
                    p.latent_scale,
                    p.output_offset,
                    p.z_init,
                    p.output_scale,
                ],
                &w,
            )),
            Weights::Float(_) => Err(Error::Decode("not a fixed-point model file")),
        }
    })
}

fn decode_aligned(bytes: &[u8]) -> Result<(ModelSpec, Precision), Error> {
    let p: Parsed<'_> = parse(bytes, None)?;
    let [_, (_, l), (_, h), (_, d), _] = p.dims.usizes();
    let f = p.dims.forcing as usize;
    let ni = f * (1 + p.play) + l;
    let v = |x: &[f32]| x.to_vec();
    let [w_ih, w_hh, b, w_head, b_head, w_dec1, b_dec1, w_dec2, b_dec2, thresholds, rest, mix]: [Vec<
        f32,
    >;
        12] = match p.weights {
        Weights::Float(w) => [
            w.w_ih.dequantised(ni),
            w.w_hh.dequantised(h),
            v(w.b),
            w.w_head.dequantised(h),
            v(w.b_head),
            w.w_dec1.dequantised(l),
            v(w.b_dec1),
            w.w_dec2.dequantised(d),
            v(w.b_dec2),
            v(p.play_thresholds),
            v(p.play_rest),
            v(p.play_mix),
        ],
        Weights::Fixed(w) => {
            let vectors = [
                p.forcing_offset,
                p.latent_offset,
                p.latent_scale,
                p.output_offset,
                p.z_init,
                p.output_scale,
            ];
            unfold(
                &raw(p.precision, p.dims, p.play, vectors, &w),
                p.forcing_scale,
            )
        }
    };
    // Fixed point: the range of every entry of the forcing input, R = 2¹⁵ / (forcing_scale ·
    // forcing_gain) per channel, then each play operator's R_o.
    let input_ranges: Vec<f64> = match &p.weights {
        Weights::Fixed(w) => {
            let g = |v: &[f32], i: usize| v.get(i).map_or(0.0, |&x| f64::from(x));
            let range = |j: usize| 32768.0 / (g(p.forcing_scale, j) * g(w.forcing_gain, j));
            (0..f)
                .map(range)
                .chain(file_operator_ranges(w.play_mix, f, p.play, &range))
                .collect()
        }
        Weights::Float(_) => Vec::new(),
    };
    let fixed = match &p.weights {
        Weights::Fixed(_) => Some((p.latent_scale, &input_ranges[..])),
        Weights::Float(_) => None,
    };
    let skip = p.skip.map(|view| SkipSpec {
        factors: skip::factors_from(&view),
        w: skip::weights_from(&view, l, fixed),
    });
    let spec = ModelSpec {
        dims: p.dims,
        dt_s: p.dt_s,
        dof_names: p.dof_names.split('\n').map(String::from).collect(),
        forcing_offset: v(p.forcing_offset),
        forcing_scale: v(p.forcing_scale),
        latent_offset: v(p.latent_offset),
        latent_scale: v(p.latent_scale),
        output_offset: v(p.output_offset),
        output_scale: v(p.output_scale),
        z_init: v(p.z_init),
        w_ih,
        w_hh,
        b,
        w_head,
        b_head,
        w_dec1,
        b_dec1,
        w_dec2,
        b_dec2,
        play: (p.play > 0).then_some(PlaySpec {
            per_channel: p.play,
            thresholds,
            rest,
            mix: (!mix.is_empty()).then_some(mix),
        }),
        envelope: p.envelope.map(|e| EnvelopeSpec {
            mean: v(e.mean),
            inv_cov: v(e.inv_cov),
            limit: e.limit,
            min: v(e.min),
            max: v(e.max),
        }),
        skip,
        inertia: p.inertia.map(|w| InertiaSpec { w: w.to_vec() }),
    };
    Ok((spec, p.precision))
}
