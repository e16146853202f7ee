//! Host side of the model file (feature `std`): an owned [`ModelSpec`] with run-time sizes,
//! and the three things done with it, one file each:
//!
//! - `writer`: [`encode`] (quantising for int8 and fixed point) and the byte-level writer;
//! - `fixed`: the fixed-point quantiser (folded scalings, row exponents, accumulator bound);
//! - `reader`: [`decode`], any valid file back into a spec, and [`decode_fixed`], the raw
//!   integers of a fixed-point file;
//! - `skip`: the latent skip's wire form (factor indices, weights in every precision) and
//!   its fixed-point folding;
//! - `random`: [`ModelSpec::random`] and [`random_forcing`], seeded, realistic models and
//!   forcing for tests, benchmarks and the firmware check.
//!
//! rom-train exports through this module: fill a [`ModelSpec`] (weights row-major `[out][in]`
//! like PyTorch's `Linear.weight`, LSTM gate blocks i, f, g, o) and call [`encode`].

use std::string::String;
use std::vec::Vec;

use crate::error::Error;
use crate::format::Dims;

pub(crate) mod fixed;
mod random;
mod reader;
mod skip;
pub(crate) mod writer;

pub use fixed::{FixedSpec, DEFAULT_FORCING_RANGE};
pub use random::random_forcing;
pub use reader::{decode, decode_fixed, decode_fixed_skip, FixedSkip};
pub use writer::{encode, encode_with_forcing_range};

/// Everything a model file holds, owned and with run-time sizes; the quantities and names of
/// docs/rom-math.md. Matrices are row-major `[out][in]` `Vec<f32>`s.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSpec {
    /// Layer sizes.
    pub dims: Dims,
    /// Sample period, seconds (> 0).
    pub dt_s: f32,
    /// `output` DOF names in output order (study: [`study_dof_names`]); each non-empty printable
    /// ASCII without spaces.
    pub dof_names: Vec<String>,
    /// `forcing` offsets, N or N·m: `s = (u − forcing_offset) / forcing_scale`.
    pub forcing_offset: Vec<f32>,
    /// `forcing` scales (> 0), N or N·m.
    pub forcing_scale: Vec<f32>,
    /// `latent` offsets: `ẑ = (z − latent_offset) / latent_scale`.
    pub latent_offset: Vec<f32>,
    /// `latent` scales (> 0).
    pub latent_scale: Vec<f32>,
    /// `output` offsets, m: `x = x̂ · output_scale + output_offset`.
    pub output_offset: Vec<f32>,
    /// `output` scales (> 0), m.
    pub output_scale: Vec<f32>,
    /// `latent` values of the structure at rest, in the bottleneck's units, each in [−1, 1].
    pub z_init: Vec<f32>,
    /// LSTM input weights `[4·hidden][forcing + latent]` (scaled forcing columns first).
    pub w_ih: Vec<f32>,
    /// LSTM recurrent weights `[4·hidden][hidden]`.
    pub w_hh: Vec<f32>,
    /// LSTM bias `[4·hidden]` (PyTorch's `b_ih + b_hh`).
    pub b: Vec<f32>,
    /// Linear head `[latent][hidden]`.
    pub w_head: Vec<f32>,
    /// Head bias `[latent]`.
    pub b_head: Vec<f32>,
    /// Decoder hidden layer (tanh) `[dec_hidden][latent]`.
    pub w_dec1: Vec<f32>,
    /// Decoder hidden bias `[dec_hidden]`.
    pub b_dec1: Vec<f32>,
    /// Decoder output layer (linear) `[output][dec_hidden]`.
    pub w_dec2: Vec<f32>,
    /// Decoder output bias `[output]`.
    pub b_dec2: Vec<f32>,
    /// Play operators on the scaled forcing (their outputs follow the scaled forcing in the
    /// LSTM's input, so `w_ih` has `forcing · (1 + per_channel) + latent` columns); `None`: the
    /// study's LSTM on the scaled forcing alone.
    pub play: Option<PlaySpec>,
    /// Training envelope of the scaled forcing; `None`: the step reports no envelope status.
    pub envelope: Option<EnvelopeSpec>,
    /// Latent skip: a static polynomial of the LSTM's forcing input added to the head's
    /// output; `None`: the study's head alone.
    pub skip: Option<SkipSpec>,
    /// Quasi-static inertia correction added to the physical output (format version 6);
    /// `None`: the output is the decoder's alone.
    pub inertia: Option<InertiaSpec>,
}

/// The quasi-static inertia correction of docs/rom-math.md ("Inertia correction"): after the
/// physical output `x_k` of step `k`, `x_k ← x_k + w · (s_k − 2 s_{k−1} + s_{k−2})`, the
/// second difference of the scaled forcing over the last three steps (at the first step after
/// a reset `s_{k−1} = s_{k−2} = s_k`, so it adds nothing). rom-train takes `w` from the full
/// model, `−K0⁻¹ M K0⁻¹ B` at the soil's initial tangent, with the forcing scales and `1/dt²`
/// folded in; it is not fitted.
#[derive(Debug, Clone, PartialEq)]
pub struct InertiaSpec {
    /// Weights `[output][forcing]`, row-major, metres per scaled-forcing unit of second
    /// difference (finite).
    pub w: Vec<f32>,
}

/// The latent skip of docs/rom-math.md ("Latent skip"): `T` terms, each the product of at most
/// three entries of the LSTM's forcing input `v_f = [s ; y]` (scaled forcing, then the play
/// outputs channel by channel: `forcing · (1 + play)` entries), weighted into the normalised
/// latent: `ẑ ← ẑ + w · m(v_f)`.
#[derive(Debug, Clone, PartialEq)]
pub struct SkipSpec {
    /// Each term's factor indices into `v_f` (at most three, an index repeated for a power;
    /// none: the constant 1). rom-train's `LatentSkip::factors` gives them in this form.
    pub factors: Vec<Vec<usize>>,
    /// Weights `[latent][terms]`, row-major, normalised latent units.
    pub w: Vec<f32>,
}

impl SkipSpec {
    /// Number of terms `T`.
    pub fn terms(&self) -> usize {
        self.factors.len()
    }
}

/// Play (backlash) operators on the scaled forcing `s`, docs/rom-math.md "Play operators":
/// per channel `c` the same number of thresholds `r[c][j] ≥ 0`, state `y[c][j]` starting at
/// `rest[c]`, each step `y ← max(s_c − r, min(s_c + r, y))`.
///
/// With a [`mix`](Self::mix) (format version 5) the `forcing · per_channel` operators keep
/// their order and their thresholds, but operator `o = c · per_channel + j` reads
/// `u_o = Σ_k mix[o][k] · s_k` instead of `s_c`, and starts at `Σ_k mix[o][k] · rest[k]`.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaySpec {
    /// Operators per channel (`P` ≥ 1); the stage has `forcing · P` operators.
    pub per_channel: usize,
    /// `[forcing][per_channel]` thresholds, finite, ≥ 0, in the units of each operator's
    /// input (scaled units, or those of the mixed input).
    pub thresholds: Vec<f32>,
    /// `[forcing]` rest inputs (the scaled forcing of the structure at rest), finite.
    pub rest: Vec<f32>,
    /// `[forcing · per_channel][forcing]` weights, finite: each operator's combination of the
    /// scaled forcing; `None`: operator `(c, j)` reads channel `c`. Every precision: f32 in
    /// f32 and int8 files, Q15 integers of each operator's own unit in fixed point (FORMAT.md,
    /// "Play mix (version 5)").
    pub mix: Option<Vec<f32>>,
}

/// Where the training forcing lies, in scaled units: inside ⇔
/// `√((s − μ)ᵀ Σ⁻¹ (s − μ)) ≤ limit` and `min ≤ s ≤ max` per channel.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvelopeSpec {
    /// Mean `μ` `[forcing]`.
    pub mean: Vec<f32>,
    /// Inverse covariance `Σ⁻¹` `[forcing][forcing]`, row-major.
    pub inv_cov: Vec<f32>,
    /// Largest Mahalanobis distance inside (finite, ≥ 0).
    pub limit: f32,
    /// Per-channel minimum `[forcing]`.
    pub min: Vec<f32>,
    /// Per-channel maximum `[forcing]` (≥ `min`).
    pub max: Vec<f32>,
}

/// Names of the study's outputs: `x1`..`x31` then `y1`..`y31` (node 1 at the mudline).
pub fn study_dof_names() -> Vec<String> {
    dof_names_for(62)
}

/// `x1`..`x⌈n/2⌉` then `y1`..`y⌊n/2⌋`; for 62 the study's names.
fn dof_names_for(n: usize) -> Vec<String> {
    let nx = n.div_ceil(2);
    (1..=nx)
        .map(|i| format!("x{i}"))
        .chain((1..=n - nx).map(|i| format!("y{i}")))
        .collect()
}

impl ModelSpec {
    /// Play operators per forcing channel (0 without a play stage).
    pub fn play_count(&self) -> usize {
        self.play.as_ref().map_or(0, |p| p.per_channel)
    }

    /// Whether the play operators read combinations of the scaled forcing ([`PlaySpec::mix`]).
    pub fn has_play_mix(&self) -> bool {
        self.play.as_ref().is_some_and(|p| p.mix.is_some())
    }

    /// Terms of the latent skip (0 without one).
    pub fn skip_terms(&self) -> usize {
        self.skip.as_ref().map_or(0, SkipSpec::terms)
    }

    /// Entries of the LSTM's forcing input `[s ; y]`: `forcing · (1 + play_count)`, the
    /// values the latent skip's factor indices point into.
    pub fn forcing_inputs(&self) -> usize {
        let f = self.dims.forcing as usize;
        f + f * self.play_count()
    }

    /// Columns of `w_ih`: `forcing · (1 + play_count) + latent`.
    pub fn lstm_inputs(&self) -> usize {
        let f = self.dims.forcing as usize;
        f + f * self.play_count() + self.dims.latent as usize
    }

    /// `(name, values, expected length)` of every array, in file order.
    fn arrays(&self) -> [(&'static str, &[f32], usize); 16] {
        let [f, l, h, d, o] = self.dims.usizes().map(|(_, v)| v);
        let lstm_in = self.lstm_inputs();
        [
            ("forcing_offset", &self.forcing_offset, f),
            ("forcing_scale", &self.forcing_scale, f),
            ("latent_offset", &self.latent_offset, l),
            ("latent_scale", &self.latent_scale, l),
            ("output_offset", &self.output_offset, o),
            ("output_scale", &self.output_scale, o),
            ("z_init", &self.z_init, l),
            ("w_ih", &self.w_ih, 4 * h * lstm_in),
            ("w_hh", &self.w_hh, 4 * h * h),
            ("b", &self.b, 4 * h),
            ("w_head", &self.w_head, l * h),
            ("b_head", &self.b_head, l),
            ("w_dec1", &self.w_dec1, d * l),
            ("b_dec1", &self.b_dec1, d),
            ("w_dec2", &self.w_dec2, o * d),
            ("b_dec2", &self.b_dec2, o),
        ]
    }

    /// The play and envelope arrays that are present, as [`ModelSpec::arrays`].
    fn extra_arrays(&self) -> Vec<(&'static str, &[f32], usize)> {
        let f = self.dims.forcing as usize;
        let mut v: Vec<(&'static str, &[f32], usize)> = Vec::new();
        if let Some(p) = &self.play {
            v.push(("play_thresholds", &p.thresholds, f * p.per_channel));
            v.push(("play_rest", &p.rest, f));
            if let Some(m) = &p.mix {
                v.push(("play_mix", m, f * p.per_channel * f));
            }
        }
        if let Some(s) = &self.skip {
            v.push(("w_skip", &s.w, self.dims.latent as usize * s.terms()));
        }
        if let Some(e) = &self.envelope {
            v.push(("envelope_mean", &e.mean, f));
            v.push(("envelope_inv_cov", &e.inv_cov, f * f));
            v.push(("envelope_min", &e.min, f));
            v.push(("envelope_max", &e.max, f));
        }
        if let Some(i) = &self.inertia {
            v.push(("w_inertia", &i.w, self.dims.output as usize * f));
        }
        v
    }

    /// Checks that every array has the length its dimensions imply (in elements).
    fn check_lengths(&self) -> Result<(), Error> {
        for (field, value) in self.dims.usizes() {
            if value == 0 || value > u16::MAX as usize {
                return Err(Error::InvalidDimension { field, value });
            }
        }
        if let Some(p) = &self.play {
            if p.per_channel == 0 || p.per_channel > crate::load::MAX_PLAY {
                return Err(Error::InvalidDimension {
                    field: "play",
                    value: p.per_channel,
                });
            }
        }
        if let Some(s) = &self.skip {
            if s.terms() == 0 || s.terms() > crate::format::MAX_SKIP_TERMS {
                return Err(Error::InvalidDimension {
                    field: "skip_terms",
                    value: s.terms(),
                });
            }
            let inputs = self.forcing_inputs();
            for (t, f) in s.factors.iter().enumerate() {
                if f.len() > crate::format::SKIP_FACTORS {
                    return Err(Error::OutOfRange {
                        field: "skip_factors",
                        index: t * crate::format::SKIP_FACTORS,
                    });
                }
                if let Some(i) = f.iter().position(|&q| q >= inputs) {
                    return Err(Error::OutOfRange {
                        field: "skip_factors",
                        index: t * crate::format::SKIP_FACTORS + i,
                    });
                }
            }
            if let Some(index) = s.w.iter().position(|v| !v.is_finite()) {
                return Err(Error::NonFinite {
                    field: "w_skip",
                    index,
                });
            }
        }
        for (field, v, n) in self.arrays().into_iter().chain(self.extra_arrays()) {
            if v.len() != n {
                return Err(Error::BadLength {
                    field,
                    expected: n,
                    found: v.len(),
                });
            }
        }
        if self.dof_names.len() != self.dims.output as usize {
            return Err(Error::BadDofNames {
                reason: "number of names differs from the output dimension",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn study_names_are_x1_to_x31_then_y1_to_y31() {
        let n = study_dof_names();
        assert_eq!(n.len(), 62);
        assert_eq!((n[0].as_str(), n[30].as_str()), ("x1", "x31"));
        assert_eq!((n[31].as_str(), n[61].as_str()), ("y1", "y31"));
    }
}
