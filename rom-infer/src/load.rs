//! The validating parser: every check of FORMAT.md's "What a loader checks", in that order,
//! from the raw bytes to [`Parsed`], the borrowed views that [`crate::Model::from_bytes`] and
//! (with `std`) `decode` build on.

use crate::error::{postcard_kind, Error};
use crate::fixed::kernel::QMatrix;
use crate::fixed::FixedWeights;
use crate::format::{
    check_positive, crc32, f32s, i16s, i32s, i8s, u16s, Activation, Dims, Extension, Extension3,
    Extension4, Extension5, Extension6, ModelFile, Precision, WireBlob, WireEnvelope, WireMatrix,
    CRC_LEN, FORMAT_VERSION, MAGIC, MAX_SKIP_TERMS, OLDEST_VERSION, SKIP_FACTORS, SKIP_NO_FACTOR,
};
use crate::tensor::Matrix;

/// A fully validated model file with run-time sizes: what both loaders build on.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Parsed<'a> {
    pub precision: Precision,
    pub dims: Dims,
    pub dt_s: f32,
    pub dof_names: &'a str,
    pub forcing_offset: &'a [f32],
    pub forcing_scale: &'a [f32],
    pub latent_offset: &'a [f32],
    pub latent_scale: &'a [f32],
    pub output_offset: &'a [f32],
    pub output_scale: &'a [f32],
    pub z_init: &'a [f32],
    /// Play operators per forcing channel (0: no play stage).
    pub play: usize,
    /// f32 and int8 files: `forcing · play` thresholds (scaled units, ≥ 0), channel-major;
    /// empty for fixed point (whose integer thresholds are in [`FixedWeights`]).
    pub play_thresholds: &'a [f32],
    /// f32 and int8 files with a play stage: `forcing` rest inputs (scaled units); else empty.
    pub play_rest: &'a [f32],
    /// f32 and int8 files: the play operators' mixing matrix, `forcing · play` rows of
    /// `forcing` finite weights (operator `o = c · play + j`); empty: operator `(c, j)` reads
    /// `s_c`. Always empty for fixed point, whose integer mix is in [`FixedWeights`].
    pub play_mix: &'a [f32],
    pub envelope: Option<EnvelopeView<'a>>,
    /// The latent skip, if the file has one.
    pub skip: Option<SkipView<'a>>,
    /// The inertia correction's `[output][forcing]` finite f32 weights (every precision), if
    /// the file has one (format version 6).
    pub inertia: Option<&'a [f32]>,
    pub weights: Weights<'a>,
}

/// The validated latent skip: `terms` ≥ 1 terms of at most three factors, every factor index
/// below `forcing · (1 + play)`, [`SKIP_NO_FACTOR`] only after a term's factors.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SkipView<'a> {
    pub terms: usize,
    /// `terms × SKIP_FACTORS` indices.
    pub factors: &'a [u16],
    pub w: SkipWeights<'a>,
}

/// The skip's `[latent][terms]` weights: f32 for the f32 engine (f32 and int8 files), i32
/// with one exponent per row (−31..=0) for the integer engine.
#[derive(Debug, Clone, Copy)]
pub(crate) enum SkipWeights<'a> {
    Float(Matrix<'a>),
    Fixed { w: &'a [i32], e: &'a [i8] },
}

/// The validated training envelope (scaled forcing units): finite, `limit ≥ 0`, `min ≤ max`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct EnvelopeView<'a> {
    pub limit: f32,
    pub mean: &'a [f32],
    /// `forcing × forcing`, row-major.
    pub inv_cov: &'a [f32],
    pub min: &'a [f32],
    pub max: &'a [f32],
}

/// Largest number of play operators per channel a file may declare: far above any useful
/// model, and small enough that `forcing · (1 + play)` cannot overflow a 32-bit `usize`.
pub(crate) const MAX_PLAY: usize = 1024;

/// The layers, for the f32 engine (f32 and int8 files) or the integer engine (fixed point).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Weights<'a> {
    Float(FloatWeights<'a>),
    Fixed(FixedWeights<'a>),
}

/// The layers of an f32 or int8 file (docs/rom-math.md names).
#[derive(Debug, Clone, Copy)]
pub(crate) struct FloatWeights<'a> {
    pub w_ih: Matrix<'a>,
    pub w_hh: Matrix<'a>,
    pub b: &'a [f32],
    pub w_head: Matrix<'a>,
    pub b_head: &'a [f32],
    pub w_dec1: Matrix<'a>,
    pub b_dec1: &'a [f32],
    pub w_dec2: Matrix<'a>,
    pub b_dec2: &'a [f32],
}

/// Smallest byte string worth looking at: magic, a one-byte version and the CRC.
const MIN_LEN: usize = MAGIC.len() + 1 + CRC_LEN;

/// Checks, in this order: length, magic, version, CRC, 4-byte alignment of `bytes`, postcard
/// body (no trailing bytes), dimensions (against `expected` if given, then non-zero and overflow-free), activations, DOF
/// names, every array length, finiteness of every f32, scales > 0, `z_init` ∈ [−1, 1].
pub(crate) fn parse(bytes: &[u8], expected: Option<Dims>) -> Result<Parsed<'_>, Error> {
    if bytes.len() < MIN_LEN {
        return Err(Error::Truncated {
            len: bytes.len(),
            min: MIN_LEN,
        });
    }
    let (magic, after_magic) = bytes.split_at_checked(MAGIC.len()).ok_or(Error::BadMagic)?;
    if magic != MAGIC {
        return Err(Error::BadMagic);
    }
    // The version is read before the CRC so a file from a newer writer says so, rather than
    // "corrupted".
    let (version, _) = postcard::take_from_bytes::<u16>(after_magic)
        .map_err(|e| Error::Decode(postcard_kind(e)))?;
    if !(OLDEST_VERSION..=FORMAT_VERSION).contains(&version) {
        return Err(Error::UnsupportedVersion {
            found: version,
            supported: FORMAT_VERSION,
        });
    }
    let body_len = bytes.len() - CRC_LEN; // cannot underflow: len >= MIN_LEN > CRC_LEN
    let (body, crc_bytes) = bytes.split_at_checked(body_len).ok_or(Error::Truncated {
        len: bytes.len(),
        min: MIN_LEN,
    })?;
    let stored = <[u8; 4]>::try_from(crc_bytes)
        .map(u32::from_le_bytes)
        .map_err(|_| Error::Truncated {
            len: bytes.len(),
            min: MIN_LEN,
        })?;
    let computed = crc32(body);
    if stored != computed {
        return Err(Error::CrcMismatch { stored, computed });
    }
    if (bytes.as_ptr() as usize) % 4 != 0 {
        return Err(Error::Misaligned { field: "file" });
    }
    let (file, rest) = postcard::take_from_bytes::<ModelFile<'_>>(body)
        .map_err(|e| Error::Decode(postcard_kind(e)))?;
    // Version 1 ends after `dec2`; version 2 adds the fixed-point gains, version 3 the play
    // stage and the envelope.
    let (ext, rest) = if version >= 2 {
        postcard::take_from_bytes::<Extension<'_>>(rest)
            .map_err(|e| Error::Decode(postcard_kind(e)))?
    } else {
        (Extension::default(), rest)
    };
    let (ext3, rest) = if version >= 3 {
        postcard::take_from_bytes::<Extension3<'_>>(rest)
            .map_err(|e| Error::Decode(postcard_kind(e)))?
    } else {
        (Extension3::default(), rest)
    };
    let (ext4, rest) = if version >= 4 {
        postcard::take_from_bytes::<Extension4<'_>>(rest)
            .map_err(|e| Error::Decode(postcard_kind(e)))?
    } else {
        (Extension4::default(), rest)
    };
    let (ext5, rest) = if version >= 5 {
        postcard::take_from_bytes::<Extension5<'_>>(rest)
            .map_err(|e| Error::Decode(postcard_kind(e)))?
    } else {
        (Extension5::default(), rest)
    };
    let (ext6, rest) = if version >= 6 {
        postcard::take_from_bytes::<Extension6<'_>>(rest)
            .map_err(|e| Error::Decode(postcard_kind(e)))?
    } else {
        (Extension6::default(), rest)
    };
    if !rest.is_empty() {
        return Err(Error::TrailingBytes(rest.len()));
    }
    if file.precision.is_fixed() && version < 2 {
        return Err(Error::PrecisionNeedsVersion { version, needs: 2 });
    }
    validate(&file, &ext, &ext3, &ext4, &ext5, &ext6, expected)
}

fn validate<'a>(
    file: &ModelFile<'a>,
    ext: &Extension<'a>,
    ext3: &Extension3<'a>,
    ext4: &Extension4<'a>,
    ext5: &Extension5<'a>,
    ext6: &Extension6<'a>,
    expected: Option<Dims>,
) -> Result<Parsed<'a>, Error> {
    let dims = file.dims;
    if let Some(exp) = expected {
        for ((field, want), (_, found)) in exp.usizes().into_iter().zip(dims.usizes()) {
            if want != found {
                return Err(Error::DimensionMismatch {
                    field,
                    expected: want,
                    found,
                });
            }
        }
    }
    for (field, value) in dims.usizes() {
        // 2^16 per dimension keeps every byte count below 2^32 (4 · 4·2^16 · 2^16 would not,
        // but the product checks below catch that) and is far above any model that fits a MCU.
        if value == 0 || value > u16::MAX as usize {
            return Err(Error::InvalidDimension { field, value });
        }
    }
    let [dec1_act, dec2_act] = file.dec_activations;
    if dec1_act != Activation::Tanh {
        return Err(Error::UnsupportedActivation { layer: "dec1" });
    }
    if dec2_act != Activation::Identity {
        return Err(Error::UnsupportedActivation { layer: "dec2" });
    }
    if !(file.dt_s.is_finite()) {
        return Err(Error::NonFinite {
            field: "dt_s",
            index: 0,
        });
    }
    if file.dt_s <= 0.0 {
        return Err(Error::NonPositiveScale {
            field: "dt_s",
            index: 0,
        });
    }
    let [(_, forcing), (_, latent), (_, hidden), (_, dec_hidden), (_, output)] = dims.usizes();
    check_dof_names(file.dof_names, output)?;

    let vec = |field: &'static str, blob: WireBlob<'a>, n: usize| f32s(field, blob.data, n);
    let scale = |field: &'static str, blob: WireBlob<'a>, n: usize| -> Result<&'a [f32], Error> {
        let v = vec(field, blob, n)?;
        check_positive(field, v)?;
        Ok(v)
    };
    let p = file.precision;
    let gates = hidden.checked_mul(4).ok_or(Error::InvalidDimension {
        field: "hidden",
        value: hidden,
    })?;
    let play = ext3.play as usize;
    if play > MAX_PLAY {
        return Err(Error::InvalidDimension {
            field: "play",
            value: play,
        });
    }
    // forcing ≤ 2¹⁶ − 1 and play ≤ 2¹⁰: every product below stays under 2³¹.
    let operators = forcing * play;
    let lstm_in = forcing + operators + latent;
    let (play_thresholds, play_rest) = if p.is_fixed() {
        (&[][..], &[][..])
    } else {
        let t = vec("play_thresholds", ext3.play_thresholds, operators)?;
        if let Some(index) = t.iter().position(|r| *r < 0.0) {
            return Err(Error::OutOfRange {
                field: "play_thresholds",
                index,
            });
        }
        let rest_len = if play > 0 { forcing } else { 0 };
        (t, vec("play_rest", ext3.play_rest, rest_len)?)
    };
    let (play_mix, fixed_mix) = match play_mix(ext5, p, forcing, operators)? {
        PlayMix::None => (&[][..], &[][..]),
        PlayMix::Float(m) => (m, &[][..]),
        PlayMix::Fixed(m) => (&[][..], m),
    };
    let envelope = match &ext3.envelope {
        None => None,
        Some(e) => Some(envelope(e, forcing)?),
    };
    let skip = skip(ext4, p, forcing + operators, latent)?;
    // f32 in every precision; forcing, output ≤ 2¹⁶ − 1: the product stays under 2³².
    let inertia = match ext6.inertia.data {
        [] => None,
        data => Some(f32s("w_inertia", data, output * forcing)?),
    };
    let parsed = Parsed {
        precision: p,
        dims,
        dt_s: file.dt_s,
        dof_names: file.dof_names,
        forcing_offset: vec("forcing_offset", file.forcing_offset, forcing)?,
        forcing_scale: scale("forcing_scale", file.forcing_scale, forcing)?,
        latent_offset: vec("latent_offset", file.latent_offset, latent)?,
        latent_scale: scale("latent_scale", file.latent_scale, latent)?,
        output_offset: vec("output_offset", file.output_offset, output)?,
        output_scale: scale("output_scale", file.output_scale, output)?,
        z_init: vec("z_init", file.z_init, latent)?,
        play,
        play_thresholds,
        play_rest,
        play_mix,
        envelope,
        skip,
        inertia,
        weights: if p.is_fixed() {
            Weights::Fixed(fixed(file, ext, ext3, fixed_mix, p, scale)?)
        } else {
            for (field, blob) in [
                ("forcing_gain", ext.forcing_gain),
                ("output_gain", ext.output_gain),
            ] {
                if !blob.data.is_empty() {
                    return Err(Error::BadLength {
                        field,
                        expected: 0,
                        found: blob.data.len(),
                    });
                }
            }
            Weights::Float(FloatWeights {
                w_ih: Matrix::new("w_ih", p, file.lstm.w_ih, gates, lstm_in)?,
                w_hh: Matrix::new("w_hh", p, file.lstm.w_hh, gates, hidden)?,
                b: vec("b", file.lstm.b, gates)?,
                w_head: Matrix::new("w_head", p, file.head.w, latent, hidden)?,
                b_head: vec("b_head", file.head.b, latent)?,
                w_dec1: Matrix::new("w_dec1", p, file.dec1.w, dec_hidden, latent)?,
                b_dec1: vec("b_dec1", file.dec1.b, dec_hidden)?,
                w_dec2: Matrix::new("w_dec2", p, file.dec2.w, output, dec_hidden)?,
                b_dec2: vec("b_dec2", file.dec2.b, output)?,
            })
        },
    };
    for (index, z) in parsed.z_init.iter().enumerate() {
        if !(-1.0..=1.0).contains(z) {
            return Err(Error::OutOfRange {
                field: "z_init",
                index,
            });
        }
    }
    Ok(parsed)
}

/// The latent skip's checks: term count ≤ [`MAX_SKIP_TERMS`] (0: no skip, every blob empty),
/// `terms × 3` factor indices each below `inputs` (the LSTM's forcing input) or
/// [`SKIP_NO_FACTOR`] after the term's last factor, and `[latent][terms]` weights of the
/// file's
/// engine (f32; fixed point i32 with one exponent per row in −31..=0; the skip's sum is i64, so
/// no accumulator bound applies).
fn skip<'a>(
    e: &Extension4<'a>,
    p: Precision,
    inputs: usize,
    latent: usize,
) -> Result<Option<SkipView<'a>>, Error> {
    let terms = e.skip_terms as usize;
    if terms > MAX_SKIP_TERMS {
        return Err(Error::InvalidDimension {
            field: "skip_terms",
            value: terms,
        });
    }
    if terms == 0 {
        for (field, blob) in [
            ("skip_factors", e.skip_factors),
            ("w_skip", e.skip_w.values),
            ("w_skip", e.skip_w.row_scales),
        ] {
            if !blob.data.is_empty() {
                return Err(Error::BadLength {
                    field,
                    expected: 0,
                    found: blob.data.len(),
                });
            }
        }
        return Ok(None);
    }
    // terms ≤ 2¹³, latent ≤ 2¹⁶: every product below stays under 2³¹.
    let factors = u16s("skip_factors", e.skip_factors.data, terms * SKIP_FACTORS)?;
    for (t, term) in factors.chunks_exact(SKIP_FACTORS).enumerate() {
        let mut ended = false;
        for (i, &q) in term.iter().enumerate() {
            if q == SKIP_NO_FACTOR {
                ended = true;
            } else if ended || usize::from(q) >= inputs {
                return Err(Error::OutOfRange {
                    field: "skip_factors",
                    index: t * SKIP_FACTORS + i,
                });
            }
        }
    }
    let w = if p.is_fixed() {
        let exps = i8s("w_skip", e.skip_w.row_scales.data, latent)?;
        if let Some(index) = exps.iter().position(|v| !(-31..=0).contains(v)) {
            return Err(Error::OutOfRange {
                field: "w_skip",
                index,
            });
        }
        let w = i32s("w_skip", e.skip_w.values.data, latent * terms)?;
        let limit = crate::fixed::skip::W_MAX;
        if let Some(index) = w.iter().position(|v| !(-limit..=limit).contains(v)) {
            return Err(Error::OutOfRange {
                field: "w_skip",
                index,
            });
        }
        SkipWeights::Fixed { w, e: exps }
    } else {
        // f32 in int8 files too: a fitted skip's weights cancel each other (measured: int8
        // weights turned a hysteretic model's 0.5 % NMSE into 96 %), and they are few.
        SkipWeights::Float(Matrix::new(
            "w_skip",
            Precision::F32,
            e.skip_w,
            latent,
            terms,
        )?)
    };
    Ok(Some(SkipView { terms, factors, w }))
}

/// The play mix's checks: empty, or `operators` rows of `forcing` weights, which needs play
/// operators (else [`Error::BadLength`] with expected length 0). f32 and int8 files: finite f32
/// weights, returned here; fixed point: Q15 i32 weights within ±2¹⁵ and every row within the
/// accumulator bound, returned as integers (the f32 view stays empty).
fn play_mix<'a>(
    e: &Extension5<'a>,
    p: Precision,
    forcing: usize,
    operators: usize,
) -> Result<PlayMix<'a>, Error> {
    let data = e.play_mix.data;
    if data.is_empty() {
        return Ok(PlayMix::None);
    }
    if operators == 0 {
        return Err(Error::BadLength {
            field: "play_mix",
            expected: 0,
            found: data.len(),
        });
    }
    // operators ≤ 2¹⁶ · 2¹⁰: the product with forcing can exceed a 32-bit usize.
    let len = operators
        .checked_mul(forcing)
        .ok_or(Error::InvalidDimension {
            field: "play_mix",
            value: operators,
        })?;
    if p.is_fixed() {
        let m = i32s("play_mix", data, len)?;
        crate::fixed::play::check_mix(m, forcing)?;
        Ok(PlayMix::Fixed(m))
    } else {
        Ok(PlayMix::Float(f32s("play_mix", data, len)?))
    }
}

/// A validated play mix in the file's engine's form.
#[derive(Debug, Clone, Copy)]
enum PlayMix<'a> {
    None,
    Float(&'a [f32]),
    Fixed(&'a [i32]),
}

/// The envelope's checks: lengths, finite values, `limit ≥ 0`, `min ≤ max` per channel.
fn envelope<'a>(e: &WireEnvelope<'a>, forcing: usize) -> Result<EnvelopeView<'a>, Error> {
    if !e.limit.is_finite() {
        return Err(Error::NonFinite {
            field: "envelope_limit",
            index: 0,
        });
    }
    if e.limit < 0.0 {
        return Err(Error::OutOfRange {
            field: "envelope_limit",
            index: 0,
        });
    }
    let view = EnvelopeView {
        limit: e.limit,
        mean: f32s("envelope_mean", e.mean.data, forcing)?,
        inv_cov: f32s(
            "envelope_inv_cov",
            e.inv_cov.data,
            forcing
                .checked_mul(forcing)
                .ok_or(Error::InvalidDimension {
                    field: "forcing",
                    value: forcing,
                })?,
        )?,
        min: f32s("envelope_min", e.min.data, forcing)?,
        max: f32s("envelope_max", e.max.data, forcing)?,
    };
    if let Some(index) = view.min.iter().zip(view.max).position(|(lo, hi)| lo > hi) {
        return Err(Error::OutOfRange {
            field: "envelope_max",
            index,
        });
    }
    Ok(view)
}

/// The fixed-point layers: lengths, exponent ranges, the gains, and the accumulator bound
/// `Σ_k |q[r][k]| · 2¹⁵ + |b[r]| ≤ 2³¹ − 1` of every row (for the gates over `w_ih` and `w_hh`
/// together), which makes overflow impossible for any i16 input.
fn fixed<'a>(
    file: &ModelFile<'a>,
    ext: &Extension<'a>,
    ext3: &Extension3<'a>,
    play_mix: &'a [i32],
    p: Precision,
    scale: impl Fn(&'static str, WireBlob<'a>, usize) -> Result<&'a [f32], Error>,
) -> Result<FixedWeights<'a>, Error> {
    let [f, l, h, d, o] = file.dims.usizes().map(|(_, v)| v);
    let gates = 4 * h; // h <= u16::MAX, checked
    let play = ext3.play as usize; // <= MAX_PLAY, checked
    let lstm_in = f + f * play + l;
    let play_thresholds = i32s("play_thresholds", ext3.play_thresholds.data, f * play)?;
    if let Some(index) = play_thresholds
        .iter()
        .position(|r| !(0..=crate::fixed::PLAY_R_MAX).contains(r))
    {
        return Err(Error::OutOfRange {
            field: "play_thresholds",
            index,
        });
    }
    let rest_len = if play > 0 { f } else { 0 };
    let play_rest = i32s("play_rest", ext3.play_rest.data, rest_len)?;
    if let Some(index) = play_rest.iter().position(|r| !(-32768..=32767).contains(r)) {
        return Err(Error::OutOfRange {
            field: "play_rest",
            index,
        });
    }
    let matrix = |field: &'static str, m: &WireMatrix<'a>, rows: usize, cols: usize| {
        let n = rows
            .checked_mul(cols)
            .ok_or(Error::InvalidDimension { field, value: rows })?;
        Ok::<_, Error>(if p == Precision::Fixed8 {
            QMatrix::I8(i8s(field, m.values.data, n)?)
        } else {
            QMatrix::I16(i16s(field, m.values.data, n)?)
        })
    };
    let exps = |field: &'static str, blob: WireBlob<'a>, n: usize, lo: i8, hi: i8| {
        let e = i8s(field, blob.data, n)?;
        match e.iter().position(|v| !(lo..=hi).contains(v)) {
            Some(index) => Err(Error::OutOfRange { field, index }),
            None => Ok(e),
        }
    };
    // Version 4 lets `w_hh` carry exponents of its own; before it, the field is empty.
    let e_hh = file.lstm.w_hh.row_scales;
    if file.version < 4 && !e_hh.data.is_empty() {
        return Err(Error::BadLength {
            field: "w_hh",
            expected: 0,
            found: file.lstm.w_hh.row_scales.data.len(),
        });
    }
    let e_dec2 = exps("w_dec2", file.dec2.w.row_scales, o, i8::MIN, i8::MAX)?;
    #[cfg(not(any(test, feature = "std")))]
    let _ = e_dec2;
    let w = FixedWeights {
        forcing_gain: scale("forcing_gain", ext.forcing_gain, f)?,
        output_gain: scale("output_gain", ext.output_gain, o)?,
        play_thresholds,
        play_rest,
        play_mix,
        w_ih: matrix("w_ih", &file.lstm.w_ih, gates, lstm_in)?,
        w_hh: matrix("w_hh", &file.lstm.w_hh, gates, h)?,
        e_gate: exps("w_ih", file.lstm.w_ih.row_scales, gates, -31, -1)?,
        // Empty (shared with `w_ih`) or one exponent per gate row.
        e_hh: i8s("w_hh", e_hh.data, e_hh.data.len().min(gates))?,
        b: i32s("b", file.lstm.b.data, gates)?,
        w_head: matrix("w_head", &file.head.w, l, h)?,
        e_head: exps("w_head", file.head.w.row_scales, l, -31, 0)?,
        b_head: i32s("b_head", file.head.b.data, l)?,
        w_dec1: matrix("w_dec1", &file.dec1.w, d, l)?,
        e_dec1: exps("w_dec1", file.dec1.w.row_scales, d, -31, -1)?,
        b_dec1: i32s("b_dec1", file.dec1.b.data, d)?,
        w_dec2: matrix("w_dec2", &file.dec2.w, o, d)?,
        #[cfg(any(test, feature = "std"))]
        e_dec2,
        b_dec2: i32s("b_dec2", file.dec2.b.data, o)?,
    };
    crate::fixed::check_gates(&w, lstm_in, h)?;
    check_bound("w_head", &[(&w.w_head, h)], w.b_head)?;
    check_bound("w_dec1", &[(&w.w_dec1, l)], w.b_dec1)?;
    check_bound("w_dec2", &[(&w.w_dec2, d)], w.b_dec2)?;
    Ok(w)
}

/// Row `r`'s worst accumulator, `Σ_k |q[r][k]| · 2¹⁵ + |b[r]|` over the given matrices (each
/// with its column count), must not exceed 2³¹ − 1: inputs are i16, so |x| ≤ 2¹⁵.
pub(crate) fn check_bound(
    field: &'static str,
    parts: &[(&QMatrix<'_>, usize)],
    b: &[i32],
) -> Result<(), Error> {
    for (row, &bias) in b.iter().enumerate() {
        let mut sum = u64::from(bias.unsigned_abs());
        for (m, cols) in parts {
            let mut l1 = 0u64;
            for k in (row * cols..(row + 1) * cols).take_while(|&k| k < m.len()) {
                l1 += u64::from(m.get(k).unwrap_or(0).unsigned_abs());
            }
            sum += l1 << 15;
        }
        if sum > i32::MAX as u64 {
            return Err(Error::AccumulatorOverflow { field, row });
        }
    }
    Ok(())
}

/// `output` names separated by single `\n`, each non-empty printable ASCII without spaces.
fn check_dof_names(names: &str, output: usize) -> Result<(), Error> {
    let mut count = 0usize;
    for name in names.split('\n') {
        if name.is_empty() {
            return Err(Error::BadDofNames {
                reason: "empty name",
            });
        }
        if !name.bytes().all(|c| c.is_ascii_graphic()) {
            return Err(Error::BadDofNames {
                reason: "name with a character outside printable ASCII",
            });
        }
        count += 1;
    }
    if count != output {
        return Err(Error::BadDofNames {
            reason: "number of names differs from the output dimension",
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{decode, encode, Model, ModelSpec};
    use proptest::prelude::*;

    const SMALL: Dims = Dims {
        forcing: 2,
        latent: 2,
        hidden: 3,
        dec_hidden: 3,
        output: 2,
    };
    type Small<'a> = Model<'a, 2, 2, 3, 3, 2>;
    const ALL: [Precision; 4] = [
        Precision::F32,
        Precision::Int8,
        Precision::Fixed16,
        Precision::Fixed8,
    ];

    fn small_file(precision: Precision) -> Vec<u8> {
        encode(&ModelSpec::random(9, SMALL), precision).unwrap()
    }

    /// `bytes` with its last four bytes replaced by the CRC of the rest: lets a test reach the
    /// checks behind the CRC.
    fn reseal(mut bytes: Vec<u8>) -> Vec<u8> {
        let n = bytes.len() - CRC_LEN;
        let crc = crc32(&bytes[..n]);
        bytes[n..].copy_from_slice(&crc.to_le_bytes());
        bytes
    }

    /// `bytes` with `edits` (offset, value) written into the body after the magic and version,
    /// or, with `tail`, into its last `tail` bytes (offsets taken modulo that span), resealed.
    fn mutated(mut bytes: Vec<u8>, tail: Option<usize>, edits: &[(usize, u8)]) -> Vec<u8> {
        let body_len = bytes.len() - CRC_LEN;
        let from = tail.map_or(5, |t| body_len.saturating_sub(t).max(5));
        for &(at, value) in edits {
            bytes[from + at % (body_len - from)] = value;
        }
        reseal(bytes)
    }

    /// Five steps of `model` on a ramp of the first load keep every latent in [−1, 1] (or NaN).
    fn latent_stays_clamped<
        const L: usize,
        const H: usize,
        const D: usize,
        const O: usize,
        const P: usize,
    >(
        model: &Model<'_, 2, L, H, D, O, P>,
    ) -> Result<(), proptest::test_runner::TestCaseError> {
        let mut state = model.new_state();
        for k in 0..5 {
            model.step(&mut state, &[k as f32 * 1.0e6, -2.0e7]);
            for z in state.latent() {
                proptest::prop_assert!(z.is_nan() || (-1.0..=1.0).contains(z));
            }
        }
        Ok(())
    }

    /// Serialises a hand-built body (with alignment padding, empty gains) and a correct CRC.
    fn write(file: &ModelFile<'_>) -> Vec<u8> {
        crate::spec::writer::write_file(
            file,
            &Extension::default(),
            &Extension3::default(),
            &Extension4::default(),
            &Extension5::default(),
            &Extension6::default(),
        )
        .unwrap()
    }

    /// Decodes `bytes`, lets `edit` change the body, and writes it back (with the file's
    /// version-2 gains) with a fresh CRC.
    fn edited<'a>(bytes: &'a [u8], edit: impl FnOnce(&mut ModelFile<'a>)) -> Vec<u8> {
        let body = &bytes[..bytes.len() - CRC_LEN];
        let (mut file, rest) = postcard::take_from_bytes::<ModelFile<'a>>(body).unwrap();
        let (ext, rest) = postcard::take_from_bytes::<Extension<'a>>(rest).unwrap();
        let (ext3, rest) = postcard::take_from_bytes::<Extension3<'a>>(rest).unwrap();
        let ext4: Extension4<'a> = postcard::from_bytes(rest).unwrap();
        edit(&mut file);
        crate::spec::writer::write_file(
            &file,
            &ext,
            &ext3,
            &ext4,
            &Extension5::default(),
            &Extension6::default(),
        )
        .unwrap()
    }

    #[test]
    fn the_file_starts_with_magic_and_version_and_ends_with_its_crc() {
        let f = small_file(Precision::F32);
        assert_eq!(&f[..4], b"SSIR");
        assert_eq!(f[4], 4, "version 4 as a one-byte varint");
        assert_eq!(f[5], 0, "precision F32 = variant 0");
        let n = f.len() - 4;
        assert_eq!(
            u32::from_le_bytes(f[n..].try_into().unwrap()),
            crc32(&f[..n])
        );
        assert_eq!(
            small_file(Precision::Int8)[5],
            1,
            "precision Int8 = variant 1"
        );
    }

    #[test]
    fn every_truncation_is_rejected() {
        for precision in ALL {
            let f = small_file(precision);
            assert!(Small::from_bytes(&f).is_ok());
            for len in 0..f.len() {
                assert!(
                    Small::from_bytes(&f[..len]).is_err(),
                    "prefix of {len} bytes accepted"
                );
            }
            let mut longer = f.clone();
            longer.push(0);
            assert!(Small::from_bytes(&longer).is_err());
        }
    }

    #[test]
    fn every_single_bit_flip_is_rejected() {
        for precision in ALL {
            let f = small_file(precision);
            for byte in 0..f.len() {
                for bit in 0..8 {
                    let mut g = f.clone();
                    g[byte] ^= 1 << bit;
                    let err = Small::from_bytes(&g).unwrap_err();
                    // Bytes 0..4 are the magic, byte 4 the version (bit 7 makes it the
                    // non-canonical two-byte varint 0x81 0x00 = 1, which the CRC then catches);
                    // everything else, the CRC included, must be caught by the CRC.
                    let expected_kind = match byte {
                        0..=3 => matches!(err, Error::BadMagic),
                        4 => matches!(
                            err,
                            Error::UnsupportedVersion { .. } | Error::CrcMismatch { .. }
                        ),
                        _ => matches!(err, Error::CrcMismatch { .. }),
                    };
                    assert!(expected_kind, "byte {byte} bit {bit}: {err:?}");
                }
            }
        }
    }

    #[test]
    fn short_and_foreign_inputs_name_the_problem() {
        assert_eq!(
            Small::from_bytes(&[]).unwrap_err(),
            Error::Truncated { len: 0, min: 9 }
        );
        assert_eq!(
            Small::from_bytes(b"PK\x03\x04 not a model").unwrap_err(),
            Error::BadMagic
        );
        let mut v4 = small_file(Precision::F32);
        v4[4] = 7;
        assert_eq!(
            Small::from_bytes(&v4).unwrap_err(),
            Error::UnsupportedVersion {
                found: 7,
                supported: 6
            }
        );
        v4[4] = 0;
        assert_eq!(
            Small::from_bytes(&v4).unwrap_err(),
            Error::UnsupportedVersion {
                found: 0,
                supported: 6
            }
        );
    }

    #[test]
    fn arrays_are_aligned_and_a_misaligned_file_or_array_is_rejected() {
        let f = small_file(Precision::F32);
        // Every f32 array starts at a file offset divisible by 4.
        let body = &f[..f.len() - CRC_LEN];
        let file: ModelFile<'_> = postcard::from_bytes(body).unwrap();
        for blob in [
            file.forcing_scale,
            file.z_init,
            file.lstm.w_hh.values,
            file.dec2.b,
        ] {
            assert_eq!((blob.data.as_ptr() as usize - f.as_ptr() as usize) % 4, 0);
            assert!(blob.pad.len() < 4 && blob.pad.iter().all(|&b| b == 0));
        }
        // The same bytes one address further on.
        let mut words = vec![0u32; f.len() / 4 + 2];
        let shifted = &mut bytemuck::cast_slice_mut::<u32, u8>(&mut words)[1..f.len() + 1];
        shifted.copy_from_slice(&f);
        assert_eq!(
            Small::from_bytes(shifted).unwrap_err(),
            Error::Misaligned { field: "file" }
        );
        assert!(decode(shifted).is_ok(), "the host decoder realigns");
        // A writer that forgets the padding: one byte removed from the first pad that has any.
        let first_padded = [
            file.forcing_offset,
            file.forcing_scale,
            file.latent_offset,
            file.latent_scale,
        ]
        .into_iter()
        .position(|b| !b.pad.is_empty())
        .unwrap();
        let names = [
            "forcing_offset",
            "forcing_scale",
            "latent_offset",
            "latent_scale",
        ];
        let mut edited_file = file;
        let blobs = [
            &mut edited_file.forcing_offset,
            &mut edited_file.forcing_scale,
            &mut edited_file.latent_offset,
            &mut edited_file.latent_scale,
        ];
        for (i, b) in blobs.into_iter().enumerate() {
            if i == first_padded {
                b.pad = &b.pad[1..];
            }
        }
        let mut buf = vec![0u8; 4096];
        let n = postcard::to_slice(&edited_file, &mut buf).unwrap().len();
        buf.truncate(n);
        // The version-2 extension of an f32 file (two empty blobs), the version-3 extension
        // without play stage or envelope (count 0, two empty blobs, `None`), then room for the
        // CRC.
        buf.extend_from_slice(&[0; 4]);
        buf.extend_from_slice(&[0; 6]);
        // The version-4 extension without a skip: count 0, an empty blob, an empty matrix.
        buf.extend_from_slice(&[0; 7]);
        buf.extend_from_slice(&[0; 4]);
        let bad = reseal(buf);
        assert_eq!(
            Small::from_bytes(&bad).unwrap_err(),
            Error::Misaligned {
                field: names[first_padded]
            }
        );
    }

    #[test]
    fn a_hostile_length_behind_a_valid_crc_is_rejected() {
        let f = small_file(Precision::F32);
        // Offset 17 = magic 4 + version 1 + precision 1 + 5 one-byte dims + 2 activations + dt 4:
        // the varint length of `dof_names` ("x1\ny1", 5 bytes). Replace it by 2³² − 1.
        assert_eq!(f[17], 5);
        let mut g = f[..17].to_vec();
        g.extend_from_slice(&[0xff, 0xff, 0xff, 0xff, 0x0f]);
        g.extend_from_slice(&f[18..]);
        let g = reseal(g);
        assert_eq!(
            Small::from_bytes(&g).unwrap_err(),
            Error::Decode("unexpected end of data")
        );
        // A usize-overflowing varint (ten continuation bytes).
        let mut h = f[..17].to_vec();
        h.extend_from_slice(&[0xff; 10]);
        h.extend_from_slice(&f[18..]);
        assert!(matches!(
            Small::from_bytes(&reseal(h)).unwrap_err(),
            Error::Decode(_)
        ));
    }

    #[test]
    fn each_content_check_fires_behind_a_valid_crc() {
        let f = small_file(Precision::F32);
        let nan = f32::NAN.to_le_bytes().repeat(2);
        let zero = 0.0f32.to_le_bytes().repeat(2);
        let neg = (-1.0f32).to_le_bytes().repeat(2);
        let big = 1.5f32.to_le_bytes().repeat(2);
        let three = [0u8; 12];
        let cases: Vec<(Vec<u8>, Error)> = vec![
            (
                edited(&f, |m| m.forcing_scale.data = &nan),
                Error::NonFinite {
                    field: "forcing_scale",
                    index: 0,
                },
            ),
            (
                edited(&f, |m| m.latent_scale.data = &zero),
                Error::NonPositiveScale {
                    field: "latent_scale",
                    index: 0,
                },
            ),
            (
                edited(&f, |m| m.output_scale.data = &neg),
                Error::NonPositiveScale {
                    field: "output_scale",
                    index: 0,
                },
            ),
            (
                edited(&f, |m| m.z_init.data = &big),
                Error::OutOfRange {
                    field: "z_init",
                    index: 0,
                },
            ),
            (
                edited(&f, |m| m.output_offset.data = &three),
                Error::BadLength {
                    field: "output_offset",
                    expected: 8,
                    found: 12,
                },
            ),
            (
                edited(&f, |m| m.lstm.b.data = &nan),
                Error::BadLength {
                    field: "b",
                    expected: 48,
                    found: 8,
                },
            ),
            (
                edited(&f, |m| m.dt_s = 0.0),
                Error::NonPositiveScale {
                    field: "dt_s",
                    index: 0,
                },
            ),
            (
                edited(&f, |m| m.dt_s = f32::INFINITY),
                Error::NonFinite {
                    field: "dt_s",
                    index: 0,
                },
            ),
            (
                edited(&f, |m| {
                    m.dec_activations = [Activation::Tanh, Activation::Tanh]
                }),
                Error::UnsupportedActivation { layer: "dec2" },
            ),
            (
                edited(&f, |m| m.dec_activations = [Activation::Identity; 2]),
                Error::UnsupportedActivation { layer: "dec1" },
            ),
            (
                edited(&f, |m| m.dof_names = "x1"),
                Error::BadDofNames {
                    reason: "number of names differs from the output dimension",
                },
            ),
            (
                edited(&f, |m| m.dof_names = "x1\n"),
                Error::BadDofNames {
                    reason: "empty name",
                },
            ),
            (
                edited(&f, |m| m.dof_names = "x 1\ny1"),
                Error::BadDofNames {
                    reason: "name with a character outside printable ASCII",
                },
            ),
            (
                edited(&f, |m| m.head.w.row_scales.data = &zero),
                Error::BadLength {
                    field: "w_head",
                    expected: 0,
                    found: 8,
                },
            ),
            (
                edited(&f, |m| m.dims.hidden = 0),
                Error::DimensionMismatch {
                    field: "hidden",
                    expected: 3,
                    found: 0,
                },
            ),
        ];
        for (i, (bytes, want)) in cases.into_iter().enumerate() {
            assert_eq!(Small::from_bytes(&bytes).unwrap_err(), want, "case {i}");
        }
        // Dimension checks without compiled sizes (the host decoder): zero and absurd sizes.
        let zero_dim = edited(&f, |m| m.dims.output = 0);
        assert_eq!(
            decode(&zero_dim).unwrap_err(),
            Error::InvalidDimension {
                field: "output",
                value: 0
            }
        );
        let huge = edited(&f, |m| m.dims.hidden = u32::MAX);
        assert_eq!(
            decode(&huge).unwrap_err(),
            Error::InvalidDimension {
                field: "hidden",
                value: u32::MAX as usize
            }
        );
    }

    #[test]
    fn a_fixed_point_row_at_the_accumulator_bound_loads_and_one_more_is_refused() {
        // Gate row 0 of a fixed16 file edited to Σ|q| · 2¹⁵ + |b| = 65 535 · 32 768 + 32 767 =
        // 2³¹ − 1 exactly: the largest accumulator any i16 input can produce still fits, so it
        // loads; the bias one larger is refused, as is the weight one larger.
        let f = small_file(Precision::Fixed16);
        let ncols_hh = 3usize;
        let mut ih: Vec<u8> = {
            let body = &f[..f.len() - CRC_LEN];
            let file: ModelFile<'_> = postcard::from_bytes(body).unwrap();
            file.lstm.w_ih.values.data.to_vec()
        };
        let row0 = [32767i16, -32767, 1, 0];
        for (k, v) in row0.iter().enumerate() {
            ih[2 * k..2 * k + 2].copy_from_slice(&v.to_le_bytes());
        }
        let hh_zero = {
            let body = &f[..f.len() - CRC_LEN];
            let file: ModelFile<'_> = postcard::from_bytes(body).unwrap();
            let mut v = file.lstm.w_hh.values.data.to_vec();
            v[..2 * ncols_hh].fill(0);
            v
        };
        let with_bias = |bias: i32, ih: &[u8]| {
            let body = &f[..f.len() - CRC_LEN];
            let file: ModelFile<'_> = postcard::from_bytes(body).unwrap();
            let mut b = file.lstm.b.data.to_vec();
            b[..4].copy_from_slice(&bias.to_le_bytes());
            edited(&f, |m| {
                m.lstm.w_ih.values.data = Vec::leak(ih.to_vec());
                m.lstm.w_hh.values.data = Vec::leak(hh_zero.clone());
                m.lstm.w_hh.row_scales.data = &[]; // shared exponents: no shift
                m.lstm.b.data = Vec::leak(b);
            })
        };
        let at_bound = with_bias(-32767, &ih);
        let model = Small::from_bytes(&at_bound).unwrap();
        let mut state = model.new_state();
        for k in 0..50 {
            // Forcing far beyond the range: the scaled inputs sit at ±2¹⁵.
            let s = if k % 2 == 0 { 1.0e12 } else { -1.0e12 };
            let x = model.step(&mut state, &[s, -s]);
            assert!(x.iter().all(|v| v.is_finite()));
            assert!(state.latent().iter().all(|z| (-1.0..1.0).contains(z)));
        }
        assert_eq!(
            Small::from_bytes(&with_bias(32768, &ih)).unwrap_err(),
            Error::AccumulatorOverflow {
                field: "gates",
                row: 0
            }
        );
        ih[4..6].copy_from_slice(&2i16.to_le_bytes());
        assert_eq!(
            Small::from_bytes(&with_bias(32767, &ih)).unwrap_err(),
            Error::AccumulatorOverflow {
                field: "gates",
                row: 0
            }
        );
    }

    #[test]
    fn a_version_1_file_loads_and_fixed_point_needs_version_2() {
        // A version-1 file is a version-2 f32 file without the two trailing (empty) gain blobs.
        let v2 = small_file(Precision::F32);
        let body = &v2[..v2.len() - CRC_LEN];
        let file: ModelFile<'_> = postcard::from_bytes(body).unwrap();
        let v1 = write(&ModelFile { version: 1, ..file });
        assert!(v1.len() < v2.len());
        let (a, b) = (
            Small::from_bytes(&v1).unwrap(),
            Small::from_bytes(&v2).unwrap(),
        );
        let (mut sa, mut sb) = (a.new_state(), b.new_state());
        for k in 0..20 {
            let forcing = [k as f32 * 1.0e6, -3.0e7];
            assert_eq!(a.step(&mut sa, &forcing), b.step(&mut sb, &forcing));
        }
        let q = small_file(Precision::Fixed16);
        let body = &q[..q.len() - CRC_LEN];
        let file: ModelFile<'_> = postcard::from_bytes(body).unwrap();
        let old = write(&ModelFile { version: 1, ..file });
        assert_eq!(
            Small::from_bytes(&old).unwrap_err(),
            Error::PrecisionNeedsVersion {
                version: 1,
                needs: 2
            }
        );
    }

    #[test]
    fn fixed_point_exponents_and_gains_are_checked() {
        let f = small_file(Precision::Fixed16);
        let body = &f[..f.len() - CRC_LEN];
        let file: ModelFile<'_> = postcard::from_bytes(body).unwrap();
        let mut e = file.lstm.w_ih.row_scales.data.to_vec();
        e[2] = 0; // gate rows need e ≤ −1 (a right shift into Q16)
        let bad = edited(&f, |m| m.lstm.w_ih.row_scales.data = Vec::leak(e));
        assert_eq!(
            Small::from_bytes(&bad).unwrap_err(),
            Error::OutOfRange {
                field: "w_ih",
                index: 2
            }
        );
        let some = [1u8; 5];
        let bad = edited(&f, |m| m.lstm.w_hh.row_scales.data = &some);
        assert!(matches!(
            Small::from_bytes(&bad).unwrap_err(),
            Error::BadLength { field: "w_hh", .. }
        ));
        // A recurrent exponent coarser than its row's input exponent (a right shift) is refused.
        let mut e = file.lstm.w_ih.row_scales.data.to_vec();
        e[3] = (e[3] as i8 + 1) as u8;
        let bad = edited(&f, |m| m.lstm.w_hh.row_scales.data = Vec::leak(e));
        assert_eq!(
            Small::from_bytes(&bad).unwrap_err(),
            Error::OutOfRange {
                field: "w_hh",
                index: 3
            }
        );
        // Before version 4 the field must be empty.
        let copy = file.lstm.w_ih.row_scales.data.to_vec();
        let old = edited(&f, |m| {
            m.version = 3;
            m.lstm.w_hh.row_scales.data = Vec::leak(copy);
        });
        assert!(matches!(
            Small::from_bytes(&old).unwrap_err(),
            Error::BadLength { field: "w_hh", .. }
        ));
    }

    #[test]
    fn recurrent_exponents_equal_to_the_shared_ones_compute_the_same_bits_as_none() {
        // Empty `w_hh` exponents (files before version 4) mean "shared with `w_ih`": the same
        // weights with explicit copies of those exponents (shift 0) give the same bits, and so
        // does the version-3 file with the field empty.
        for p in [Precision::Fixed16, Precision::Fixed8] {
            let f = small_file(p);
            let body = &f[..f.len() - CRC_LEN];
            let file: ModelFile<'_> = postcard::from_bytes(body).unwrap();
            let shared = file.lstm.w_ih.row_scales.data.to_vec();
            let explicit = edited(&f, |m| m.lstm.w_hh.row_scales.data = Vec::leak(shared));
            let v3 = edited(&f, |m| {
                m.version = 3;
                m.lstm.w_hh.row_scales.data = &[];
            });
            let (a, b) = (
                Small::from_bytes(&explicit).unwrap(),
                Small::from_bytes(&v3).unwrap(),
            );
            let (mut sa, mut sb) = (a.new_state(), b.new_state());
            for k in 0..40 {
                let forcing = [(k as f32 * 0.7).sin() * 3.0e7, 1.0e7];
                assert_eq!(a.step(&mut sa, &forcing), b.step(&mut sb, &forcing));
                assert_eq!(sa.latent(), sb.latent());
            }
        }
    }

    #[test]
    fn the_shifted_gate_bound_is_exact() {
        // Gate row 0 of a fixed16 file: input part Σ|q| = 16 383, recurrent part one weight
        // 32 767 with an exponent one finer (shift 1). Bound (FORMAT.md):
        // (16 383 · 2¹⁵ + |b|) · 2 + 32 767 · 2¹⁵ = 2³¹ − 3 · 2¹⁵ + 2|b| ≤ 2³¹ − 1 for
        // |b| ≤ 49 151: that loads and runs at the limits, 49 152 is refused.
        let f = small_file(Precision::Fixed16);
        let body = &f[..f.len() - CRC_LEN];
        let file: ModelFile<'_> = postcard::from_bytes(body).unwrap();
        let mut ih = file.lstm.w_ih.values.data.to_vec();
        ih[..8].fill(0);
        ih[..2].copy_from_slice(&16383i16.to_le_bytes());
        let mut hh = file.lstm.w_hh.values.data.to_vec();
        hh[..6].fill(0);
        hh[..2].copy_from_slice(&32767i16.to_le_bytes());
        let mut e = file.lstm.w_ih.row_scales.data.to_vec();
        let e0 = e[0] as i8;
        assert!(e0 > -31, "row 0 needs room for a finer exponent");
        e[0] = (e0 - 1) as u8;
        let with_bias = |bias: i32| {
            let mut b = file.lstm.b.data.to_vec();
            b[..4].copy_from_slice(&bias.to_le_bytes());
            edited(&f, |m| {
                m.lstm.w_ih.values.data = Vec::leak(ih.clone());
                m.lstm.w_hh.values.data = Vec::leak(hh.clone());
                m.lstm.w_hh.row_scales.data = Vec::leak(e.clone());
                m.lstm.b.data = Vec::leak(b);
            })
        };
        let at_bound = with_bias(-49151);
        let model = Small::from_bytes(&at_bound).unwrap();
        let mut state = model.new_state();
        for k in 0..50 {
            let s = if k % 2 == 0 { 1.0e12 } else { -1.0e12 };
            let x = model.step(&mut state, &[s, -s]);
            assert!(x.iter().all(|v| v.is_finite()));
        }
        assert_eq!(
            Small::from_bytes(&with_bias(49152)).unwrap_err(),
            Error::AccumulatorOverflow {
                field: "gates",
                row: 0
            }
        );
    }

    #[test]
    fn int8_checks_row_scales_and_value_count() {
        let f = small_file(Precision::Int8);
        let zero = 0.0f32.to_le_bytes().repeat(2);
        let bad = edited(&f, |m| m.head.w.row_scales.data = &zero);
        assert_eq!(
            Small::from_bytes(&bad).unwrap_err(),
            Error::NonPositiveScale {
                field: "w_head",
                index: 0
            }
        );
        let short = [0u8; 5];
        let bad = edited(&f, |m| m.head.w.values.data = &short);
        assert_eq!(
            Small::from_bytes(&bad).unwrap_err(),
            Error::BadLength {
                field: "w_head",
                expected: 6,
                found: 5
            }
        );
    }

    /// A small model with 2 play operators per channel and the random cubic skip (plus the play
    /// outputs linearly and their products with the forcing: 10 + 4 + 8 = 22 terms).
    fn skip_spec() -> ModelSpec {
        ModelSpec::random_with_play(9, SMALL, 2, true).with_random_skip(9, true)
    }
    type SmallPlay<'a> = Model<'a, 2, 2, 3, 3, 2, 2>;

    /// Decodes `bytes`, lets `edit` change the version-4 skip field, and writes it back with a
    /// fresh CRC.
    fn edited_skip<'a>(bytes: &'a [u8], edit: impl FnOnce(&mut Extension4<'a>)) -> Vec<u8> {
        let body = &bytes[..bytes.len() - CRC_LEN];
        let (file, rest) = postcard::take_from_bytes::<ModelFile<'a>>(body).unwrap();
        let (ext, rest) = postcard::take_from_bytes::<Extension<'a>>(rest).unwrap();
        let (ext3, rest) = postcard::take_from_bytes::<Extension3<'a>>(rest).unwrap();
        let mut ext4: Extension4<'a> = postcard::from_bytes(rest).unwrap();
        edit(&mut ext4);
        crate::spec::writer::write_file(
            &file,
            &ext,
            &ext3,
            &ext4,
            &Extension5::default(),
            &Extension6::default(),
        )
        .unwrap()
    }

    #[test]
    fn each_skip_check_fires_behind_a_valid_crc() {
        let spec = skip_spec();
        assert_eq!(spec.skip_terms(), 22);
        for precision in ALL {
            let f = encode(&spec, precision).unwrap();
            let model = SmallPlay::from_bytes(&f).unwrap();
            assert!(model.has_skip(), "{precision:?}");
            let body = &f[..f.len() - CRC_LEN];
            let (_, rest) = postcard::take_from_bytes::<ModelFile<'_>>(body).unwrap();
            let (_, rest) = postcard::take_from_bytes::<Extension<'_>>(rest).unwrap();
            let (_, rest) = postcard::take_from_bytes::<Extension3<'_>>(rest).unwrap();
            let ext4: Extension4<'_> = postcard::from_bytes(rest).unwrap();
            let factors = ext4.skip_factors.data.to_vec();
            let with_factor = |i: usize, q: u16| {
                let mut v = factors.clone();
                v[2 * i..2 * i + 2].copy_from_slice(&q.to_le_bytes());
                edited_skip(&f, |e| e.skip_factors.data = Vec::leak(v))
            };
            // Term 0 is the constant (three sentinels): a factor after a sentinel is refused;
            // index 6 = forcing · (1 + play) is one past the forcing input.
            assert_eq!(
                SmallPlay::from_bytes(&with_factor(1, 0)).unwrap_err(),
                Error::OutOfRange {
                    field: "skip_factors",
                    index: 1
                }
            );
            assert_eq!(
                SmallPlay::from_bytes(&with_factor(3, 6)).unwrap_err(),
                Error::OutOfRange {
                    field: "skip_factors",
                    index: 3
                }
            );
            assert!(SmallPlay::from_bytes(&with_factor(3, 5)).is_ok());
            let cases: Vec<(Vec<u8>, Error)> = vec![
                (
                    edited_skip(&f, |e| e.skip_terms = MAX_SKIP_TERMS as u32 + 1),
                    Error::InvalidDimension {
                        field: "skip_terms",
                        value: MAX_SKIP_TERMS + 1,
                    },
                ),
                (
                    edited_skip(&f, |e| e.skip_terms = 21),
                    Error::BadLength {
                        field: "skip_factors",
                        expected: 2 * 3 * 21,
                        found: 2 * 3 * 22,
                    },
                ),
                (
                    edited_skip(&f, |e| e.skip_terms = 0),
                    Error::BadLength {
                        field: "skip_factors",
                        expected: 0,
                        found: 2 * 3 * 22,
                    },
                ),
                (
                    edited_skip(&f, |e| {
                        e.skip_w.values.data =
                            &e.skip_w.values.data[..e.skip_w.values.data.len() - 4]
                    }),
                    Error::BadLength {
                        field: "w_skip",
                        expected: 4 * 44,
                        found: 4 * 44 - 4,
                    },
                ),
            ];
            for (i, (bytes, want)) in cases.into_iter().enumerate() {
                assert_eq!(
                    SmallPlay::from_bytes(&bytes).unwrap_err(),
                    want,
                    "{precision:?} case {i}"
                );
            }
            match precision {
                Precision::F32 => {
                    let nan = f32::NAN.to_le_bytes().repeat(44);
                    let bad = edited_skip(&f, |e| e.skip_w.values.data = &nan);
                    assert_eq!(
                        SmallPlay::from_bytes(&bad).unwrap_err(),
                        Error::NonFinite {
                            field: "w_skip",
                            index: 0
                        }
                    );
                }
                Precision::Int8 => {
                    // The skip's weights stay f32 in int8 files: row scales are refused.
                    let one = 1.0f32.to_le_bytes().repeat(2);
                    let bad = edited_skip(&f, |e| e.skip_w.row_scales.data = &one);
                    assert_eq!(
                        SmallPlay::from_bytes(&bad).unwrap_err(),
                        Error::BadLength {
                            field: "w_skip",
                            expected: 0,
                            found: 8
                        }
                    );
                }
                _ => {
                    // Fixed point: one exponent per row, in −31..=0.
                    let ones = [1u8; 3];
                    let bad = edited_skip(&f, |e| e.skip_w.row_scales.data = &ones);
                    assert!(matches!(
                        SmallPlay::from_bytes(&bad).unwrap_err(),
                        Error::BadLength {
                            field: "w_skip",
                            ..
                        }
                    ));
                    let positive = [1u8, 0xf0];
                    let bad = edited_skip(&f, |e| e.skip_w.row_scales.data = &positive);
                    assert_eq!(
                        SmallPlay::from_bytes(&bad).unwrap_err(),
                        Error::OutOfRange {
                            field: "w_skip",
                            index: 0
                        }
                    );
                    // Every skip weight at its largest: the i64 skip sum cannot overflow, so
                    // the file loads and steps with the latent clamped.
                    let over = (1i32 << 24).to_le_bytes().repeat(44);
                    let bad = edited_skip(&f, |e| e.skip_w.values.data = Vec::leak(over));
                    assert_eq!(
                        SmallPlay::from_bytes(&bad).unwrap_err(),
                        Error::OutOfRange {
                            field: "w_skip",
                            index: 0
                        }
                    );
                    let big = ((1i32 << 24) - 1).to_le_bytes().repeat(44);
                    let bad = edited_skip(&f, |e| e.skip_w.values.data = Vec::leak(big));
                    let model = SmallPlay::from_bytes(&bad).unwrap();
                    let mut state = model.new_state();
                    for k in 0..20 {
                        let u = if k % 2 == 0 { 1.0e12 } else { -1.0e12 };
                        model.step(&mut state, &[u, -u]);
                        assert!(state.latent().iter().all(|z| (-1.0..1.0).contains(z)));
                    }
                }
            }
        }
    }

    #[test]
    fn a_version_3_file_is_a_version_4_file_without_the_skip_field_and_loads() {
        let spec = ModelSpec::random_with_play(9, SMALL, 2, true);
        let v4 = encode(&spec, Precision::F32).unwrap();
        let body = &v4[..v4.len() - CRC_LEN];
        let (file, rest) = postcard::take_from_bytes::<ModelFile<'_>>(body).unwrap();
        let (ext, rest) = postcard::take_from_bytes::<Extension<'_>>(rest).unwrap();
        let (ext3, _) = postcard::take_from_bytes::<Extension3<'_>>(rest).unwrap();
        let v3 = crate::spec::writer::write_file(
            &ModelFile { version: 3, ..file },
            &ext,
            &ext3,
            &Extension4::default(),
            &Extension5::default(),
            &Extension6::default(),
        )
        .unwrap();
        // The skip field of a file without one: count 0, an empty blob, an empty matrix (7
        // bytes), each of the three blobs with 0–3 alignment bytes.
        assert!((7..=16).contains(&(v4.len() - v3.len())));
        let (a, b) = (
            SmallPlay::from_bytes(&v3).unwrap(),
            SmallPlay::from_bytes(&v4).unwrap(),
        );
        assert!(!a.has_skip() && !b.has_skip());
        let (mut sa, mut sb) = (a.new_state(), b.new_state());
        for k in 0..20 {
            let forcing = [k as f32 * 1.0e6, -3.0e7];
            assert_eq!(a.step(&mut sa, &forcing), b.step(&mut sb, &forcing));
        }
    }

    /// `bytes` (a version-4 or -5 file) written back as version `version` with the play mix
    /// `mix` (raw bytes) and a fresh CRC.
    fn with_mix(bytes: &[u8], version: u16, mix: &[u8]) -> Vec<u8> {
        let body = &bytes[..bytes.len() - CRC_LEN];
        let (file, rest) = postcard::take_from_bytes::<ModelFile<'_>>(body).unwrap();
        let (ext, rest) = postcard::take_from_bytes::<Extension<'_>>(rest).unwrap();
        let (ext3, rest) = postcard::take_from_bytes::<Extension3<'_>>(rest).unwrap();
        let (ext4, _) = postcard::take_from_bytes::<Extension4<'_>>(rest).unwrap();
        let ext5 = Extension5 {
            play_mix: WireBlob {
                pad: &[],
                data: mix,
            },
        };
        crate::spec::writer::write_file(
            &ModelFile { version, ..file },
            &ext,
            &ext3,
            &ext4,
            &ext5,
            &Extension6::default(),
        )
        .unwrap()
    }

    #[test]
    fn each_play_mix_check_fires_behind_a_valid_crc() {
        let spec = ModelSpec::random_with_play(9, SMALL, 2, true);
        let f = encode(&spec, Precision::F32).unwrap();
        assert_eq!(f[4], 4);
        // Version 5 with an empty mix is the version-4 model: same steps, bit for bit.
        let v5 = with_mix(&f, 5, &[]);
        // An empty blob: its pad length, 0–3 pad bytes, data length 0.
        assert!((2..=5).contains(&(v5.len() - f.len())));
        let (a, b) = (
            SmallPlay::from_bytes(&f).unwrap(),
            SmallPlay::from_bytes(&v5).unwrap(),
        );
        assert!(!b.has_play_mix());
        let (mut sa, mut sb) = (a.new_state(), b.new_state());
        for k in 0..20 {
            let forcing = [k as f32 * 1.0e6, -3.0e7];
            assert_eq!(a.step(&mut sa, &forcing), b.step(&mut sb, &forcing));
        }
        // 4 operators × 2 channels of weights.
        let ok: Vec<u8> = (0..8)
            .flat_map(|i| (0.25 * i as f32).to_le_bytes())
            .collect();
        let mixed = with_mix(&f, 5, &ok);
        assert!(SmallPlay::from_bytes(&mixed).unwrap().has_play_mix());
        let mut nan = ok.clone();
        nan[20..24].copy_from_slice(&f32::NAN.to_le_bytes());
        let cases: Vec<(Vec<u8>, Error)> = vec![
            (
                with_mix(&f, 5, &ok[..28]),
                Error::BadLength {
                    field: "play_mix",
                    expected: 32,
                    found: 28,
                },
            ),
            (
                with_mix(&f, 5, &nan),
                Error::NonFinite {
                    field: "play_mix",
                    index: 5,
                },
            ),
        ];
        for (i, (bytes, want)) in cases.into_iter().enumerate() {
            assert_eq!(SmallPlay::from_bytes(&bytes).unwrap_err(), want, "case {i}");
        }
        // No mix without play operators.
        let no_play = encode(&ModelSpec::random(9, SMALL), Precision::F32).unwrap();
        assert_eq!(
            Small::from_bytes(&with_mix(&no_play, 5, &ok)).unwrap_err(),
            Error::BadLength {
                field: "play_mix",
                expected: 0,
                found: 32
            }
        );
        // Fixed point: Q15 i32 weights, each within ±2¹⁵, each row's Σ|m| · 2¹⁵ within i32.
        let ints = |v: &[i32]| -> Vec<u8> { v.iter().flat_map(|x| x.to_le_bytes()).collect() };
        let good = [32768, 0, -16384, 16384, 1000, -2000, 0, -32768];
        for p in [Precision::Fixed16, Precision::Fixed8] {
            let fixed = encode(&spec, p).unwrap();
            assert!(SmallPlay::from_bytes(&with_mix(&fixed, 5, &[])).is_ok());
            let mixed = with_mix(&fixed, 5, &ints(&good));
            assert!(
                SmallPlay::from_bytes(&mixed).unwrap().has_play_mix(),
                "{p:?}"
            );
            let mut wide = good;
            wide[5] = -32769;
            let mut heavy = good;
            heavy[6] = 32767; // row 3: 32767 + 32768 = 65535, the largest that fits
            let mut heavier = good;
            heavier[6] = -32768; // row 3: 65536 · 2¹⁵ = 2³¹
            assert!(SmallPlay::from_bytes(&with_mix(&fixed, 5, &ints(&heavy))).is_ok());
            let cases: Vec<(Vec<u8>, Error)> = vec![
                (
                    with_mix(&fixed, 5, &ints(&wide)),
                    Error::OutOfRange {
                        field: "play_mix",
                        index: 5,
                    },
                ),
                (
                    with_mix(&fixed, 5, &ints(&heavier)),
                    Error::AccumulatorOverflow {
                        field: "play_mix",
                        row: 3,
                    },
                ),
                (
                    with_mix(&fixed, 5, &ints(&good[..7])),
                    Error::BadLength {
                        field: "play_mix",
                        expected: 32,
                        found: 28,
                    },
                ),
            ];
            for (i, (bytes, want)) in cases.into_iter().enumerate() {
                assert_eq!(
                    SmallPlay::from_bytes(&bytes).unwrap_err(),
                    want,
                    "{p:?} case {i}"
                );
            }
            let no_play = encode(&ModelSpec::random(9, SMALL), p).unwrap();
            assert_eq!(
                Small::from_bytes(&with_mix(&no_play, 5, &ints(&good))).unwrap_err(),
                Error::BadLength {
                    field: "play_mix",
                    expected: 0,
                    found: 32
                },
                "{p:?}"
            );
        }
        // A version-4 file cannot carry the field: the blob is trailing bytes there.
        let v4_with_blob = with_mix(&f, 5, &ok);
        let mut relabelled = v4_with_blob.clone();
        relabelled[4] = 4;
        let relabelled = reseal(relabelled);
        assert!(matches!(
            SmallPlay::from_bytes(&relabelled).unwrap_err(),
            Error::TrailingBytes(_)
        ));
    }

    /// `bytes` (a version-4 or -5 file) written back as version 6 with the inertia weights
    /// `inertia` (raw bytes) and a fresh CRC.
    fn with_inertia(bytes: &[u8], inertia: &[u8]) -> Vec<u8> {
        let body = &bytes[..bytes.len() - CRC_LEN];
        let (file, rest) = postcard::take_from_bytes::<ModelFile<'_>>(body).unwrap();
        let (ext, rest) = postcard::take_from_bytes::<Extension<'_>>(rest).unwrap();
        let (ext3, rest) = postcard::take_from_bytes::<Extension3<'_>>(rest).unwrap();
        let (ext4, rest) = postcard::take_from_bytes::<Extension4<'_>>(rest).unwrap();
        let ext5 = if file.version >= 5 {
            postcard::take_from_bytes::<Extension5<'_>>(rest).unwrap().0
        } else {
            Extension5::default()
        };
        let ext6 = Extension6 {
            inertia: WireBlob {
                pad: &[],
                data: inertia,
            },
        };
        crate::spec::writer::write_file(
            &ModelFile { version: 6, ..file },
            &ext,
            &ext3,
            &ext4,
            &ext5,
            &ext6,
        )
        .unwrap()
    }

    #[test]
    fn each_inertia_check_fires_behind_a_valid_crc() {
        // SMALL: 2 outputs × 2 forcing channels = 4 f32 weights, in every precision.
        let ok: Vec<u8> = [0.5f32, -0.25, 1.0e-3, 2.0]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        for p in ALL {
            let f = small_file(p);
            assert_eq!(f[4], 4);
            // Version 6 with an empty blob is the version-4 model: same steps, bit for bit.
            let v6 = with_inertia(&f, &[]);
            let (a, b) = (
                Small::from_bytes(&f).unwrap(),
                Small::from_bytes(&v6).unwrap(),
            );
            assert!(!b.has_inertia());
            let (mut sa, mut sb) = (a.new_state(), b.new_state());
            for k in 0..20 {
                let forcing = [k as f32 * 1.0e6, -3.0e7];
                assert_eq!(a.step(&mut sa, &forcing), b.step(&mut sb, &forcing));
            }
            let with = with_inertia(&f, &ok);
            assert!(Small::from_bytes(&with).unwrap().has_inertia(), "{p:?}");
            assert_eq!(
                decode(&with).unwrap().0.inertia.unwrap().w,
                [0.5, -0.25, 1.0e-3, 2.0]
            );
            let mut nan = ok.clone();
            nan[8..12].copy_from_slice(&f32::NAN.to_le_bytes());
            let mut inf = ok.clone();
            inf[12..16].copy_from_slice(&f32::NEG_INFINITY.to_le_bytes());
            let mut long = ok.clone();
            long.extend_from_slice(&0.0f32.to_le_bytes());
            let cases: Vec<(Vec<u8>, Error)> = vec![
                (
                    with_inertia(&f, &ok[..12]),
                    Error::BadLength {
                        field: "w_inertia",
                        expected: 16,
                        found: 12,
                    },
                ),
                (
                    with_inertia(&f, &long),
                    Error::BadLength {
                        field: "w_inertia",
                        expected: 16,
                        found: 20,
                    },
                ),
                (
                    with_inertia(&f, &ok[..15]),
                    Error::BadLength {
                        field: "w_inertia",
                        expected: 16,
                        found: 15,
                    },
                ),
                (
                    with_inertia(&f, &nan),
                    Error::NonFinite {
                        field: "w_inertia",
                        index: 2,
                    },
                ),
                (
                    with_inertia(&f, &inf),
                    Error::NonFinite {
                        field: "w_inertia",
                        index: 3,
                    },
                ),
            ];
            for (i, (bytes, want)) in cases.into_iter().enumerate() {
                assert_eq!(
                    Small::from_bytes(&bytes).unwrap_err(),
                    want,
                    "{p:?} case {i}"
                );
                assert_eq!(decode(&bytes).unwrap_err(), want, "{p:?} case {i}");
            }
        }
        // A version-5 file cannot carry the field: the blob is trailing bytes there.
        let mut relabelled = with_inertia(&small_file(Precision::F32), &ok);
        relabelled[4] = 5;
        assert!(matches!(
            Small::from_bytes(&reseal(relabelled)).unwrap_err(),
            Error::TrailingBytes(_)
        ));
        // A newer version than this build reads says so.
        let mut v7 = small_file(Precision::F32);
        v7[4] = 7;
        assert_eq!(
            Small::from_bytes(&reseal(v7)).unwrap_err(),
            Error::UnsupportedVersion {
                found: 7,
                supported: 6
            }
        );
    }

    proptest! {
        #[test]
        fn mutated_inertia_files_never_panic(
            which in 0usize..4,
            edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..4),
            tail in any::<bool>(),
        ) {
            // Edits anywhere or (half the cases) in the last 40 bytes: the inertia field.
            let spec = ModelSpec::random(9, SMALL).with_random_inertia(9);
            let bytes = mutated(encode(&spec, ALL[which]).unwrap(), tail.then_some(40), &edits);
            if let Ok(model) = Small::from_bytes(&bytes) {
                latent_stays_clamped(&model)?;
            }
            prop_assert!(decode(&bytes).is_ok() || Small::from_bytes(&bytes).is_err());
        }

        #[test]
        fn random_bytes_are_rejected_without_panicking(bytes in proptest::collection::vec(any::<u8>(), 0..4096)) {
            prop_assert!(Small::from_bytes(&bytes).is_err());
            prop_assert!(crate::StudyModel::from_bytes(&bytes).is_err());
            prop_assert!(decode(&bytes).is_err());
        }

        #[test]
        fn random_bodies_behind_magic_version_and_crc_never_panic(body in proptest::collection::vec(any::<u8>(), 0..512)) {
            let mut bytes = b"SSIR\x02".to_vec();
            bytes.extend_from_slice(&body);
            bytes.extend_from_slice(&[0; 4]);
            let bytes = reseal(bytes);
            // Whatever the body, the compiled-size loader and the dynamic decoder agree.
            if let Ok(m) = Small::from_bytes(&bytes) {
                let (spec, _) = decode(&bytes).unwrap();
                prop_assert_eq!(spec.dims, m.dims());
            }
        }

        #[test]
        fn mutated_play_and_envelope_files_never_panic_and_keep_play_outputs_finite(
            which in 0usize..8,
            edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..4),
        ) {
            // Edits anywhere, the play, envelope and (cases 4 to 7: files of every precision
            // with a play mix) mix fields at the end included.
            let mut spec = ModelSpec::random_with_play(9, SMALL, 2, true);
            if which >= 4 {
                spec = spec.with_random_play_mix(9);
            }
            let bytes = mutated(encode(&spec, ALL[which % 4]).unwrap(), None, &edits);
            if let Ok(model) = Model::<2, 2, 3, 3, 2, 2>::from_bytes(&bytes) {
                let mut state = model.new_state();
                for k in 0..5 {
                    model.step(&mut state, &[k as f32 * 1.0e6, -2.0e7]);
                    prop_assert!(state.play().iter().flatten().all(|y| y.is_finite()));
                    let _ = state.envelope();
                }
            }
        }

        #[test]
        fn mutated_skip_files_never_panic_and_keep_the_latent_clamped(
            which in 0usize..8,
            edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..4),
            tail in any::<bool>(),
        ) {
            // Edits anywhere, or (half the cases) in the last 400 bytes: the skip field (and,
            // cases 4 to 7, the play mix after it, in every precision).
            let spec = if which >= 4 { skip_spec().with_random_play_mix(9) } else { skip_spec() };
            let bytes = mutated(encode(&spec, ALL[which % 4]).unwrap(), tail.then_some(400), &edits);
            if let Ok(model) = SmallPlay::from_bytes(&bytes) {
                latent_stays_clamped(&model)?;
            }
            prop_assert!(decode(&bytes).is_ok() || SmallPlay::from_bytes(&bytes).is_err());
        }

        #[test]
        fn mutated_valid_files_never_panic_and_keep_the_latent_clamped(
            which in 0usize..4,
            edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..4),
        ) {
            let precision = ALL[which];
            let bytes = mutated(small_file(precision), None, &edits);
            if let Ok(model) = Small::from_bytes(&bytes) {
                latent_stays_clamped(&model)?;
            }
        }
    }
}
