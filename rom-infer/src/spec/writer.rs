//! The model-file writer: [`encode`] and [`encode_with_forcing_range`] turn a [`ModelSpec`] into
//! format-v6 bytes (quantising weights for int8 and the fixed-point precisions), through a
//! byte-level writer that pads every array to a 4-byte boundary. A model without an inertia
//! correction is written as format v5 if it has a play mix, else as format v4, byte for byte
//! what the writers before v6 (and v5) produced.

use std::vec::Vec;

use super::fixed::{self, QLayer, DEFAULT_FORCING_RANGE};
use super::{skip, ModelSpec};
use crate::error::{postcard_kind, Error};
use crate::format::{
    crc32, Activation, Extension, Extension3, Extension4, Extension5, Extension6, ModelFile,
    Precision, WireBlob, WireDense, WireEnvelope, WireLstm, WireMatrix, INERTIA_VERSION, MAGIC,
    MIX_VERSION,
};

/// The version written for a model without a play mix: the last version before the mix, so
/// such a file (and its CRC) is exactly what earlier writers produced and loaders of version 4
/// still read it.
const VERSION_WITHOUT_MIX: u16 = MIX_VERSION - 1;
use crate::load::parse;

/// Per-row symmetric int8 quantisation: `scale[r] = max_k |w[r][k]| / 127` (1 for an all-zero
/// row), `q[r][k] = round(w[r][k] / scale[r])` clamped to ±127.
fn quantise(w: &[f32], cols: usize) -> (Vec<u8>, Vec<f32>) {
    let mut q = Vec::with_capacity(w.len());
    let mut scales = Vec::new();
    for row in w.chunks(cols.max(1)) {
        let max = row
            .iter()
            .fold(0.0f32, |m, v| libm::fmaxf(m, libm::fabsf(*v)));
        let scale = if max > 0.0 { max / 127.0 } else { 1.0 };
        scales.push(scale);
        q.extend(row.iter().map(|v| {
            let r = libm::fminf(libm::fmaxf(libm::roundf(v / scale), -127.0), 127.0);
            (r as i8) as u8
        }));
    }
    (q, scales)
}

fn le_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// A weight matrix as it goes on the wire: (values, row scales).
fn wire_matrix(w: &[f32], cols: usize, precision: Precision) -> (Vec<u8>, Vec<u8>) {
    if precision == Precision::Int8 {
        let (q, s) = quantise(w, cols);
        (q, le_bytes(&s))
    } else {
        (le_bytes(w), Vec::new())
    }
}

/// Fixed-point weights on the wire: i16 little-endian or i8.
fn q_bytes(q: &[i32], precision: Precision) -> Vec<u8> {
    if precision == Precision::Fixed8 {
        q.iter().map(|&v| (v as i8) as u8).collect()
    } else {
        q.iter().flat_map(|&v| (v as i16).to_le_bytes()).collect()
    }
}

/// The wire form of a quantised layer: (values, exponents), biases.
fn q_layer(layer: &QLayer, precision: Precision) -> ((Vec<u8>, Vec<u8>), Vec<u8>) {
    let exps = layer.e.iter().map(|&e| e as u8).collect();
    let bias = layer.b.iter().flat_map(|v| v.to_le_bytes()).collect();
    ((q_bytes(&layer.q, precision), exps), bias)
}

impl ModelSpec {
    /// This spec with every weight matrix replaced by its int8 round trip `scale[r] · q[r][k]`:
    /// the weights an int8 file of this spec computes with (biases and scalings unchanged).
    pub fn quantised(&self) -> ModelSpec {
        let [_, l, h, d, _] = self.dims.usizes().map(|(_, v)| v);
        let lstm_in = self.lstm_inputs();
        let dq = |w: &[f32], cols: usize| -> Vec<f32> {
            let (q, s) = quantise(w, cols);
            q.chunks(cols.max(1))
                .zip(s)
                .flat_map(|(row, s)| row.iter().map(move |&b| s * f32::from(b as i8)))
                .collect()
        };
        ModelSpec {
            w_ih: dq(&self.w_ih, lstm_in),
            w_hh: dq(&self.w_hh, h),
            w_head: dq(&self.w_head, h),
            w_dec1: dq(&self.w_dec1, l),
            w_dec2: dq(&self.w_dec2, d),
            ..self.clone()
        }
    }
}

/// Writes `spec` as a model file with the given precision: format v6 if it has an inertia
/// correction ([`ModelSpec::inertia`]), else v5 if its play operators have a mix
/// ([`crate::PlaySpec::mix`]), else format v4. The inertia weights are f32 in every precision.
///
/// Int8 quantises each weight matrix per output row (see FORMAT.md); biases, scalings and
/// `z_init` stay f32. [`Precision::Fixed16`] and [`Precision::Fixed8`] fold the scalings into
/// integer weights with the input range derived from the spec's scalings,
/// [`crate::DEFAULT_FORCING_RANGE`] standard deviations (see [`encode_with_forcing_range`] to
/// give measured ranges). The result is checked with the same validator [`crate::Model::from_bytes`]
/// uses, so a file `encode` returns always loads into a model of matching dimensions.
///
/// ```
/// use rom_infer::{decode, encode, Dims, ModelSpec, Precision};
/// let spec = ModelSpec::random(5, Dims::STUDY);
/// let f32_file = encode(&spec, Precision::F32)?;
/// assert_eq!(decode(&f32_file)?, (spec.clone(), Precision::F32)); // lossless
/// let int8_file = encode(&spec, Precision::Int8)?;
/// assert!(int8_file.len() < 20 * 1024);
/// assert_eq!(decode(&int8_file)?, (spec.quantised(), Precision::Int8));
/// # Ok::<(), rom_infer::Error>(())
/// ```
pub fn encode(spec: &ModelSpec, precision: Precision) -> Result<Vec<u8>, Error> {
    let range = vec![DEFAULT_FORCING_RANGE; spec.forcing_scale.len()];
    encode_with_forcing_range(spec, precision, &range)
}

/// [`encode`] with the range of the scaled forcing given explicitly: `forcing_range[j]` bounds
/// `|s_j| = |u_j − forcing_offset_j| / forcing_scale_j` over the data the model will see (e.g.
/// the training data's largest value with a margin). Only the fixed-point precisions use it:
/// it sets their input scale `2¹⁵ / R` (beyond R the input saturates); f32 and int8 files are
/// the same as [`encode`]'s.
///
/// Each fixed-point row gets the smallest power-of-two exponent for which its weights fit the
/// integer type and its accumulator bound holds (FORMAT.md); a model whose weights are too
/// large for any allowed exponent is refused with [`Error::Encode`] naming the layer.
///
/// ```
/// use rom_infer::{encode_with_forcing_range, Dims, ModelSpec, Precision, StudyModel};
/// let spec = ModelSpec::random(5, Dims::STUDY);
/// let file = encode_with_forcing_range(&spec, Precision::Fixed16, &[3.0; 4])?;
/// assert!(file.len() < 32 * 1024);
/// let model = StudyModel::from_bytes(&file)?;
/// assert_eq!(model.precision(), Precision::Fixed16);
/// # Ok::<(), rom_infer::Error>(())
/// ```
pub fn encode_with_forcing_range(
    spec: &ModelSpec,
    precision: Precision,
    forcing_range: &[f32],
) -> Result<Vec<u8>, Error> {
    let quantised = prepare(spec, precision, forcing_range)?;
    let bytes = write(spec, precision, quantised.as_ref())?;
    // What the quantiser guarantees (exponent ranges, accumulator bounds), checked again by
    // the loader itself.
    parse(&bytes, None)?;
    Ok(bytes)
}

/// The fixed-point contents of a file beyond the spec's f32 vectors: the folded layers, play
/// stage and mix ([`fixed::quantise`]) and the latent skip's i32 weights and row exponents.
struct Quantised {
    parts: fixed::FixedParts,
    skip: Option<(Vec<i32>, Vec<i8>)>,
}

/// Every check and the quantisation of [`encode_with_forcing_range`], without writing the
/// file: lengths and dimensions, DOF names, the contents as the loader checks them (finite
/// values, positive scales, ranges of `z_init`, the play stage, the envelope and the skip,
/// through the f32 file of the spec), then for the fixed-point precisions the forcing ranges
/// and the quantisation, which refuses weights too large for any allowed exponent.
fn prepare(
    spec: &ModelSpec,
    precision: Precision,
    forcing_range: &[f32],
) -> Result<Option<Quantised>, Error> {
    spec.check_lengths()?;
    for name in &spec.dof_names {
        if name.is_empty() || !name.bytes().all(|c| c.is_ascii_graphic()) {
            return Err(Error::BadDofNames {
                reason: "names must be non-empty printable ASCII without spaces",
            });
        }
    }
    parse(&write(spec, Precision::F32, None)?, None)?;
    if !precision.is_fixed() {
        return Ok(None);
    }
    let parts = fixed::quantise(spec, precision, forcing_range)?;
    let skip = match &spec.skip {
        Some(sk) => Some(skip::quantise(
            spec,
            sk,
            crate::fixed::skip::W_MAX,
            &parts.input_ranges,
        )?),
        None => None,
    };
    Ok(Some(Quantised { parts, skip }))
}

impl ModelSpec {
    /// Whether [`encode`] can write this spec in `precision`, and if not why: `Ok(())` exactly
    /// when `encode(self, precision)` returns a file, else the error it returns. See
    /// [`fits_with_forcing_range`](Self::fits_with_forcing_range) for what is checked.
    ///
    /// ```
    /// use rom_infer::{Dims, Error, ModelSpec, Precision};
    /// // A play mix fits every precision, fixed point included.
    /// let mixed = ModelSpec::random_with_play(3, Dims::STUDY, 8, false).with_random_play_mix(3);
    /// for p in [Precision::F32, Precision::Int8, Precision::Fixed16, Precision::Fixed8] {
    ///     assert_eq!(mixed.fits(p), Ok(()));
    /// }
    /// // Weights no fixed-point exponent can hold fit f32 and int8 only.
    /// let mut huge = ModelSpec::random(3, Dims::STUDY);
    /// huge.w_dec1[0] = 1.0e12;
    /// assert_eq!(huge.fits(Precision::Int8), Ok(()));
    /// assert!(matches!(huge.fits(Precision::Fixed16), Err(Error::Encode(m)) if m.starts_with("w_dec1")));
    /// ```
    pub fn fits(&self, precision: Precision) -> Result<(), Error> {
        let range = vec![DEFAULT_FORCING_RANGE; self.forcing_scale.len()];
        self.fits_with_forcing_range(precision, &range)
    }

    /// [`fits`](Self::fits) for [`encode_with_forcing_range`]: `Ok(())` exactly when that
    /// writes a file of this spec in `precision` with these ranges, else its error. The
    /// checks, in order: the lengths every dimension implies and the dimensions themselves
    /// ([`Error::BadLength`], [`Error::InvalidDimension`]); the DOF names
    /// ([`Error::BadDofNames`]); the contents the loader checks in every precision (finite
    /// values, scales > 0, `z_init` in [−1, 1], thresholds ≥ 0, the envelope's limit and
    /// bounds, the latent skip's factor indices); then, for [`Precision::Fixed16`] and
    /// [`Precision::Fixed8`] only, `forcing_range` (one finite value > 0 per channel) and the
    /// quantisation: a layer whose folded weights are too large for every allowed row exponent,
    /// or a latent skip whose folded weights need an exponent above 0, is refused with
    /// [`Error::Encode`] naming the field (`w_ih/w_hh`, `w_head`, `w_dec1`, `w_dec2`,
    /// `w_skip`). f32 and int8 ignore `forcing_range`. This runs the quantiser itself (the
    /// same function `encode` runs before it writes the bytes), so it costs about an encode.
    ///
    /// ```
    /// use rom_infer::{Dims, Error, ModelSpec, Precision};
    /// let spec = ModelSpec::random(3, Dims::STUDY);
    /// assert_eq!(spec.fits_with_forcing_range(Precision::Fixed8, &[3.0; 4]), Ok(()));
    /// // One range per forcing channel.
    /// assert_eq!(
    ///     spec.fits_with_forcing_range(Precision::Fixed8, &[3.0; 3]),
    ///     Err(Error::BadLength { field: "forcing_range", expected: 4, found: 3 })
    /// );
    /// ```
    pub fn fits_with_forcing_range(
        &self,
        precision: Precision,
        forcing_range: &[f32],
    ) -> Result<(), Error> {
        prepare(self, precision, forcing_range).map(|_| ())
    }
}

/// The byte writer: `spec` in `precision`, with the fixed-point contents `quantised` (required
/// for the fixed-point precisions, ignored otherwise); `spec` already checked by [`prepare`].
fn write(
    spec: &ModelSpec,
    precision: Precision,
    quantised: Option<&Quantised>,
) -> Result<Vec<u8>, Error> {
    let [_, l, h, d, _] = spec.dims.usizes().map(|(_, v)| v);
    let lstm_in = spec.lstm_inputs();
    let names = spec.dof_names.join("\n");
    let v = |x: &[f32]| le_bytes(x);
    let vecs = [
        v(&spec.forcing_offset),
        v(&spec.forcing_scale),
        v(&spec.latent_offset),
        v(&spec.latent_scale),
        v(&spec.output_offset),
        v(&spec.output_scale),
        v(&spec.z_init),
        v(&spec.b),
        v(&spec.b_head),
        v(&spec.b_dec1),
        v(&spec.b_dec2),
    ];
    let mut vecs = vecs;
    let mut mats = [
        wire_matrix(&spec.w_ih, lstm_in, precision),
        wire_matrix(&spec.w_hh, h, precision),
        wire_matrix(&spec.w_head, h, precision),
        wire_matrix(&spec.w_dec1, l, precision),
        wire_matrix(&spec.w_dec2, d, precision),
    ];
    let mut gains = (Vec::new(), Vec::new());
    // Play stage: f32 scaled units, or (fixed point, below) Q15 integers.
    let mut play = match &spec.play {
        Some(p) => (le_bytes(&p.thresholds), le_bytes(&p.rest)),
        None => (Vec::new(), Vec::new()),
    };
    // The play mix, f32 (f32 and int8 files; fixed point: Q15 integers, below).
    let mut play_mix = spec
        .play
        .as_ref()
        .and_then(|p| p.mix.as_deref())
        .map(le_bytes)
        .unwrap_or_default();
    // Latent skip: factor indices, then weights as the other matrices (fixed point: below).
    let skip_factors = spec
        .skip
        .as_ref()
        .map(skip::factor_bytes)
        .unwrap_or_default();
    // f32 in f32 and int8 files (the f32 engine), i32 with row exponents in fixed point.
    let mut skip_w = match &spec.skip {
        Some(s) => wire_matrix(&s.w, s.terms(), Precision::F32),
        None => (Vec::new(), Vec::new()),
    };
    if precision.is_fixed() {
        let Some(Quantised {
            parts,
            skip: skip_q,
        }) = quantised
        else {
            return Err(Error::Encode(
                "fixed point: the writer needs the quantised contents",
            ));
        };
        // Gate rows cover [w_ih | w_hh]; split them back into the two matrices.
        let (mut ih, mut hh) = (Vec::new(), Vec::new());
        for row in parts.gates.q.chunks(lstm_in + h) {
            let (a, b) = row.split_at(lstm_in.min(row.len()));
            ih.extend_from_slice(a);
            hh.extend_from_slice(b);
        }
        let exps = parts.gates.e.iter().map(|&e| e as u8).collect();
        mats[0] = (q_bytes(&ih, precision), exps);
        mats[1] = (
            q_bytes(&hh, precision),
            parts.e_hh.iter().map(|&e| e as u8).collect(),
        );
        vecs[7] = parts.gates.b.iter().flat_map(|v| v.to_le_bytes()).collect();
        let (head, b_head) = q_layer(&parts.head, precision);
        let (dec1, b_dec1) = q_layer(&parts.dec1, precision);
        let (dec2, b_dec2) = q_layer(&parts.dec2, precision);
        [mats[2], mats[3], mats[4]] = [head, dec1, dec2];
        [vecs[8], vecs[9], vecs[10]] = [b_head, b_dec1, b_dec2];
        gains = (le_bytes(&parts.forcing_gain), le_bytes(&parts.output_gain));
        let ints = |v: &[i32]| -> Vec<u8> { v.iter().flat_map(|x| x.to_le_bytes()).collect() };
        play = (ints(&parts.play_thresholds), ints(&parts.play_rest));
        // The mix in Q15 integers (FORMAT.md, "Play mix (version 5)").
        play_mix = ints(&parts.play_mix);
        if let Some((q, e)) = skip_q {
            skip_w = (ints(q), e.iter().map(|&v| v as u8).collect());
        }
    }
    let env = spec.envelope.as_ref().map(|e| {
        [
            le_bytes(&e.mean),
            le_bytes(&e.inv_cov),
            le_bytes(&e.min),
            le_bytes(&e.max),
        ]
    });
    let [fo, fs, lo, ls, oo, os, zi, b, bh, bd1, bd2] = &vecs;
    let [m_ih, m_hh, m_head, m_d1, m_d2] = &mats;
    fn wm((values, row_scales): &(Vec<u8>, Vec<u8>)) -> WireMatrix<'_> {
        WireMatrix {
            values: blob(values),
            row_scales: blob(row_scales),
        }
    }
    let file = ModelFile {
        magic: MAGIC,
        version: if spec.inertia.is_some() {
            INERTIA_VERSION
        } else if spec.has_play_mix() {
            MIX_VERSION
        } else {
            VERSION_WITHOUT_MIX
        },
        precision,
        dims: spec.dims,
        dec_activations: [Activation::Tanh, Activation::Identity],
        dt_s: spec.dt_s,
        dof_names: &names,
        forcing_offset: blob(fo),
        forcing_scale: blob(fs),
        latent_offset: blob(lo),
        latent_scale: blob(ls),
        output_offset: blob(oo),
        output_scale: blob(os),
        z_init: blob(zi),
        lstm: WireLstm {
            w_ih: wm(m_ih),
            w_hh: wm(m_hh),
            b: blob(b),
        },
        head: WireDense {
            w: wm(m_head),
            b: blob(bh),
        },
        dec1: WireDense {
            w: wm(m_d1),
            b: blob(bd1),
        },
        dec2: WireDense {
            w: wm(m_d2),
            b: blob(bd2),
        },
    };
    let ext = Extension {
        forcing_gain: blob(&gains.0),
        output_gain: blob(&gains.1),
    };
    let ext3 =
        Extension3 {
            play: u32::try_from(spec.play_count()).map_err(|_| Error::Encode("play count"))?,
            play_thresholds: blob(&play.0),
            play_rest: blob(&play.1),
            envelope: spec.envelope.as_ref().zip(env.as_ref()).map(
                |(e, [mean, inv_cov, min, max])| WireEnvelope {
                    limit: e.limit,
                    mean: blob(mean),
                    inv_cov: blob(inv_cov),
                    min: blob(min),
                    max: blob(max),
                },
            ),
        };
    let ext4 = Extension4 {
        skip_terms: u32::try_from(spec.skip_terms()).map_err(|_| Error::Encode("skip terms"))?,
        skip_factors: blob(&skip_factors),
        skip_w: wm(&skip_w),
    };
    let ext5 = Extension5 {
        play_mix: blob(&play_mix),
    };
    // f32 in every precision: the stage runs in f32 after the output's exit.
    let inertia = spec
        .inertia
        .as_ref()
        .map(|i| le_bytes(&i.w))
        .unwrap_or_default();
    let ext6 = Extension6 {
        inertia: blob(&inertia),
    };
    write_file(&file, &ext, &ext3, &ext4, &ext5, &ext6)
}

/// A blob whose padding `write_file` fills in.
fn blob(data: &[u8]) -> WireBlob<'_> {
    WireBlob { pad: &[], data }
}

/// Serialises `file` field by field exactly as postcard serialises `ModelFile` (a struct is the
/// concatenation of its fields), except that each blob's `pad` is recomputed from the current
/// offset so that its `data` starts at a multiple of 4; then the version-2 extension (for
/// `file.version ≥ 2`), the version-3 extension (for `file.version ≥ 3`), the version-4
/// latent skip (for `file.version ≥ 4`), the version-5 play mix (for `file.version ≥ 5`), the
/// version-6 inertia weights (for `file.version ≥ 6`) and the CRC-32.
pub(crate) fn write_file(
    file: &ModelFile<'_>,
    ext: &Extension<'_>,
    ext3: &Extension3<'_>,
    ext4: &Extension4<'_>,
    ext5: &Extension5<'_>,
    ext6: &Extension6<'_>,
) -> Result<Vec<u8>, Error> {
    let mut w = Vec::new();
    let put = |w: &mut Vec<u8>, v: &dyn erased::Put| v.put(w);
    put(&mut w, &file.magic)?;
    put(&mut w, &file.version)?;
    put(&mut w, &file.precision)?;
    put(&mut w, &file.dims)?;
    put(&mut w, &file.dec_activations)?;
    put(&mut w, &file.dt_s)?;
    put(&mut w, &file.dof_names)?;
    let vectors = [
        file.forcing_offset,
        file.forcing_scale,
        file.latent_offset,
        file.latent_scale,
        file.output_offset,
        file.output_scale,
        file.z_init,
    ];
    for v in vectors {
        put_blob(&mut w, v.data);
    }
    let matrix = |w: &mut Vec<u8>, m: &WireMatrix<'_>| {
        put_blob(w, m.values.data);
        put_blob(w, m.row_scales.data);
    };
    matrix(&mut w, &file.lstm.w_ih);
    matrix(&mut w, &file.lstm.w_hh);
    put_blob(&mut w, file.lstm.b.data);
    for layer in [&file.head, &file.dec1, &file.dec2] {
        matrix(&mut w, &layer.w);
        put_blob(&mut w, layer.b.data);
    }
    if file.version >= 2 {
        put_blob(&mut w, ext.forcing_gain.data);
        put_blob(&mut w, ext.output_gain.data);
    }
    if file.version >= 3 {
        put_varint(&mut w, ext3.play as usize);
        put_blob(&mut w, ext3.play_thresholds.data);
        put_blob(&mut w, ext3.play_rest.data);
        match &ext3.envelope {
            None => w.push(0),
            Some(e) => {
                // postcard's `Some` tag, then the fields in order.
                w.push(1);
                w.extend_from_slice(&e.limit.to_le_bytes());
                for b in [e.mean, e.inv_cov, e.min, e.max] {
                    put_blob(&mut w, b.data);
                }
            }
        }
    }
    if file.version >= 4 {
        put_varint(&mut w, ext4.skip_terms as usize);
        put_blob(&mut w, ext4.skip_factors.data);
        matrix(&mut w, &ext4.skip_w);
    }
    if file.version >= 5 {
        put_blob(&mut w, ext5.play_mix.data);
    }
    if file.version >= 6 {
        put_blob(&mut w, ext6.inertia.data);
    }
    let crc = crc32(&w);
    w.extend_from_slice(&crc.to_le_bytes());
    Ok(w)
}

/// Postcard's unsigned varint (LEB128: 7 bits per byte, low first, high bit = more).
fn put_varint(w: &mut Vec<u8>, mut n: usize) {
    while n >= 0x80 {
        w.push((n as u8 & 0x7f) | 0x80);
        n >>= 7;
    }
    w.push(n as u8);
}

/// `pad` (varint length p ∈ 0..=3, then p zero bytes) and `data` (varint length, bytes), with p
/// chosen so `data` starts at an offset divisible by 4.
fn put_blob(w: &mut Vec<u8>, data: &[u8]) {
    let mut len = Vec::new();
    put_varint(&mut len, data.len());
    let p = (4 - (w.len() + 1 + len.len()) % 4) % 4;
    w.push(p as u8);
    w.extend(std::iter::repeat_n(0u8, p));
    w.extend_from_slice(&len);
    w.extend_from_slice(data);
}

/// Postcard serialisation of one header field behind a trait object, so `write_file` lists the
/// fields in wire order without a generic closure.
mod erased {
    use super::{postcard_kind, Error, Vec};
    pub(super) trait Put {
        fn put(&self, w: &mut Vec<u8>) -> Result<(), Error>;
    }
    impl<T: serde::Serialize> Put for T {
        fn put(&self, w: &mut Vec<u8>) -> Result<(), Error> {
            *w = postcard::to_extend(self, core::mem::take(w))
                .map_err(|e| Error::Encode(postcard_kind(e)))?;
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::format::{Dims, CRC_LEN};
    use crate::spec::{decode, SkipSpec};

    /// A non-study shape whose odd sizes exercise every tail path of the writer's padding.
    const ODD: Dims = Dims {
        forcing: 3,
        latent: 5,
        hidden: 7,
        dec_hidden: 9,
        output: 11,
    };

    #[test]
    fn quantisation_error_is_at_most_half_a_step_per_entry() {
        // Symmetric rounding to the nearest multiple of scale = max|w|/127: every entry within
        // scale/2 of its original (plus f32 rounding of the product, ≤ 1 ulp of max|w|), and the
        // largest entry of each row reproduced to that ulp.
        let spec = ModelSpec::random(21, Dims::STUDY);
        let q = spec.quantised();
        let h = 45;
        for (row, qrow) in spec.w_hh.chunks(h).zip(q.w_hh.chunks(h)) {
            let max = row.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            let step = max / 127.0;
            for (w, wq) in row.iter().zip(qrow) {
                assert!(
                    (w - wq).abs() <= 0.5 * step + max * f32::EPSILON,
                    "{w} {wq}"
                );
            }
        }
        assert_eq!(q.b, spec.b, "biases stay f32");
    }

    #[test]
    fn encode_decode_round_trips() {
        // f32 is lossless; int8 comes back as the dequantised weights; both for a non-study shape
        // (odd sizes exercise every tail path of the writer's padding).
        let dims = ODD;
        let spec = ModelSpec::random(17, dims);
        let f = encode(&spec, Precision::F32).unwrap();
        assert_eq!(decode(&f).unwrap(), (spec.clone(), Precision::F32));
        let q = encode(&spec, Precision::Int8).unwrap();
        assert_eq!(decode(&q).unwrap(), (spec.quantised(), Precision::Int8));
        assert_eq!(spec.dof_names.first().map(String::as_str), Some("x1"));
        assert_eq!(spec.dof_names.last().map(String::as_str), Some("y5"));
    }

    #[test]
    fn play_and_envelope_round_trip_and_bad_values_are_refused_by_field() {
        let dims = ODD;
        let spec = ModelSpec::random_with_play(17, dims, 3, true);
        let f = encode(&spec, Precision::F32).unwrap();
        assert_eq!(
            decode(&f).unwrap(),
            (spec.clone(), Precision::F32),
            "lossless"
        );
        let q = encode(&spec, Precision::Int8).unwrap();
        assert_eq!(decode(&q).unwrap(), (spec.quantised(), Precision::Int8));
        // Fixed point: thresholds and rest come back rounded to the Q15 grid of s / R (R = 8).
        let (back, _) = decode(&encode(&spec, Precision::Fixed16).unwrap()).unwrap();
        let (a, b) = (spec.play.as_ref().unwrap(), back.play.as_ref().unwrap());
        for (x, y) in a
            .thresholds
            .iter()
            .zip(&b.thresholds)
            .chain(a.rest.iter().zip(&b.rest))
        {
            assert!((x - y).abs() <= 0.5 * 8.0 / 32768.0 + 1e-6, "{x} {y}");
        }
        assert_eq!(
            back.envelope, spec.envelope,
            "the envelope is f32 in every precision"
        );
        let bad = |edit: &dyn Fn(&mut ModelSpec)| {
            let mut s = spec.clone();
            edit(&mut s);
            encode(&s, Precision::F32).unwrap_err()
        };
        let field = |e: Error| match e {
            Error::OutOfRange { field, index } | Error::NonFinite { field, index } => {
                (field, index)
            }
            other => panic!("{other:?}"),
        };
        let p = |s: &mut ModelSpec| s.play.as_mut().unwrap().thresholds[4] = -0.1;
        assert_eq!(field(bad(&p)), ("play_thresholds", 4));
        let e = |s: &mut ModelSpec| {
            let env = s.envelope.as_mut().unwrap();
            env.min[1] = env.max[1] + 1.0;
        };
        assert_eq!(field(bad(&e)), ("envelope_max", 1));
        let l = |s: &mut ModelSpec| s.envelope.as_mut().unwrap().limit = f32::NAN;
        assert_eq!(field(bad(&l)), ("envelope_limit", 0));
        let l = |s: &mut ModelSpec| s.envelope.as_mut().unwrap().limit = -1.0;
        assert_eq!(field(bad(&l)), ("envelope_limit", 0));
        let c = |s: &mut ModelSpec| s.envelope.as_mut().unwrap().inv_cov[8] = f32::INFINITY;
        assert_eq!(field(bad(&c)), ("envelope_inv_cov", 8));
        let w = |s: &mut ModelSpec| {
            s.w_ih.truncate(4 * 7 * 8);
        };
        assert!(matches!(bad(&w), Error::BadLength { field: "w_ih", .. }));
        let z = |s: &mut ModelSpec| s.play.as_mut().unwrap().per_channel = 0;
        assert_eq!(
            bad(&z),
            Error::InvalidDimension {
                field: "play",
                value: 0
            }
        );
        // A model type compiled for another play count says so.
        assert_eq!(
            crate::Model::<3, 5, 7, 9, 11, 2>::from_bytes(&f).unwrap_err(),
            Error::DimensionMismatch {
                field: "play",
                expected: 2,
                found: 3
            }
        );
        assert!(crate::Model::<3, 5, 7, 9, 11, 3>::from_bytes(&f).is_ok());
    }

    #[test]
    fn a_play_mix_round_trips_as_version_5_and_bad_mixes_are_refused_by_field() {
        let dims = ODD;
        let plain = ModelSpec::random_with_play(17, dims, 2, true);
        let spec = plain.clone().with_random_play_mix(5);
        assert!(spec.has_play_mix() && !plain.has_play_mix());
        let f = encode(&spec, Precision::F32).unwrap();
        assert_eq!(f[4], 5, "a file with a mix is version 5");
        assert_eq!(encode(&plain, Precision::F32).unwrap()[4], 4, "without: 4");
        assert_eq!(decode(&f).unwrap(), (spec.clone(), Precision::F32));
        let q = encode(&spec, Precision::Int8).unwrap();
        assert_eq!(q[4], 5);
        assert_eq!(decode(&q).unwrap(), (spec.quantised(), Precision::Int8));
        // The file is the version-4 file of the same model plus the mix blob: 1 pad-length
        // byte, 0–3 pad bytes, a 1-byte varint length and 6 operators · 3 weights · 4 bytes.
        let without = encode(&plain, Precision::F32).unwrap();
        let extra = f.len() - without.len();
        assert!((2 + 72..=5 + 72).contains(&extra), "{extra} more bytes");
        // Fixed point holds the mix too, as version 5 (its Q15 integers: the same blob size).
        for p in [Precision::Fixed16, Precision::Fixed8] {
            let fixed = encode(&spec, p).unwrap();
            assert_eq!(fixed[4], 5, "{p:?}");
            let fixed_plain = encode(&plain, p).unwrap();
            assert_eq!(fixed_plain[4], 4, "{p:?}");
            let extra = fixed.len() as isize - fixed_plain.len() as isize;
            assert!((2 + 72 - 3..=5 + 72 + 3).contains(&extra), "{p:?}: {extra}");
        }
        let bad = |edit: &dyn Fn(&mut Vec<f32>)| {
            let mut s = spec.clone();
            edit(s.play.as_mut().unwrap().mix.as_mut().unwrap());
            encode(&s, Precision::F32).unwrap_err()
        };
        assert_eq!(
            bad(&|m| m[13] = f32::NAN),
            Error::NonFinite {
                field: "play_mix",
                index: 13
            }
        );
        assert_eq!(
            bad(&|m| {
                m.pop();
            }),
            Error::BadLength {
                field: "play_mix",
                expected: 18,
                found: 17
            }
        );
    }

    #[test]
    fn an_inertia_correction_round_trips_as_version_6_in_every_precision_and_appends_one_blob() {
        // Without the correction every file is what this writer wrote before version 6 (4, or 5
        // with a mix); with it, the same bytes with version 6, then the f32 blob, then the CRC.
        let dims = ODD;
        let all = [
            Precision::F32,
            Precision::Int8,
            Precision::Fixed16,
            Precision::Fixed8,
        ];
        let plain = ModelSpec::random_with_play(17, dims, 2, true);
        for (without, version) in [(plain.clone(), 4), (plain.with_random_play_mix(5), 5)] {
            let spec = without.clone().with_random_inertia(6);
            let w = &spec.inertia.as_ref().unwrap().w;
            assert_eq!(w.len(), 11 * 3);
            for p in all {
                let (a, b) = (encode(&without, p).unwrap(), encode(&spec, p).unwrap());
                assert_eq!((a[4], b[4]), (version, 6), "{p:?}");
                let n = a.len() - CRC_LEN;
                assert_eq!(a[..4], b[..4]);
                assert_eq!(a[5..n], b[5..n], "{p:?}: the version-5 part is unchanged");
                // From version 4: the version-5 mix field, empty (a pad-length byte, 0–3 pad
                // bytes, length 0); then a pad-length byte, 0–3 pad bytes, the 2-byte varint
                // length 132 and the 33 f32.
                let blob = &b[n..b.len() - CRC_LEN];
                let mix = if version == 4 { 2..=5 } else { 0..=0 };
                let lengths = mix.start() + 3 + 132..=mix.end() + 6 + 132;
                assert!(lengths.contains(&blob.len()), "{p:?}: {}", blob.len());
                assert_eq!(&blob[blob.len() - 132..], le_bytes(w).as_slice(), "{p:?}");
                assert_eq!((b.len() - CRC_LEN - 132) % 4, 0, "{p:?}: aligned");
                // f32 in every precision: the weights come back exactly.
                let (decoded, precision) = decode(&b).unwrap();
                assert_eq!(precision, p);
                assert_eq!(decoded.inertia, spec.inertia, "{p:?}");
                let (decoded_without, _) = decode(&a).unwrap();
                assert_eq!(decoded_without.inertia, None);
                assert_eq!(
                    ModelSpec {
                        inertia: None,
                        ..decoded
                    },
                    decoded_without,
                    "{p:?}: nothing else changes"
                );
            }
            assert_eq!(
                decode(&encode(&spec, Precision::F32).unwrap()).unwrap(),
                (spec.clone(), Precision::F32)
            );
            assert_eq!(
                decode(&encode(&spec, Precision::Int8).unwrap()).unwrap(),
                (spec.quantised(), Precision::Int8)
            );
        }
        // The writer refuses what the loader would, naming the field.
        let spec = ModelSpec::random(17, dims).with_random_inertia(6);
        let bad = |edit: &dyn Fn(&mut Vec<f32>)| {
            let mut s = spec.clone();
            edit(&mut s.inertia.as_mut().unwrap().w);
            encode(&s, Precision::Fixed8).unwrap_err()
        };
        assert_eq!(
            bad(&|w| w[20] = f32::INFINITY),
            Error::NonFinite {
                field: "w_inertia",
                index: 20
            }
        );
        assert_eq!(
            bad(&|w| w.push(0.0)),
            Error::BadLength {
                field: "w_inertia",
                expected: 33,
                found: 34
            }
        );
    }

    #[test]
    fn the_latent_skip_round_trips_in_every_precision_and_bad_terms_are_refused_by_field() {
        let dims = ODD;
        let spec = ModelSpec::random_with_play(17, dims, 2, false).with_random_skip(4, true);
        // 20 products of ≤ 3 forcing channels, 6 play outputs, 18 play × forcing products.
        assert_eq!(spec.skip_terms(), 20 + 6 + 18);
        let f = encode(&spec, Precision::F32).unwrap();
        assert_eq!(decode(&f).unwrap(), (spec.clone(), Precision::F32));
        let q = encode(&spec, Precision::Int8).unwrap();
        assert_eq!(decode(&q).unwrap(), (spec.quantised(), Precision::Int8));
        // Fixed point: the folded weight of term t in row l is w · latent_scale · Π R (R = 8),
        // quantised with the skip row's exponent e: back within half a step 2^e of it.
        for precision in [Precision::Fixed16, Precision::Fixed8] {
            let file = encode(&spec, precision).unwrap();
            let raw = crate::decode_fixed_skip(&file).unwrap().unwrap();
            let (back, _) = decode(&file).unwrap();
            let (a, b) = (spec.skip.as_ref().unwrap(), back.skip.as_ref().unwrap());
            assert_eq!(a.factors, b.factors);
            let t = a.terms();
            for l in 0..5 {
                let step = 2f64.powi(i32::from(raw.e[l]));
                for (k, fs) in a.factors.iter().enumerate() {
                    let fold = f64::from(spec.latent_scale[l]) * 8f64.powi(fs.len() as i32);
                    let err = (f64::from(a.w[l * t + k]) - f64::from(b.w[l * t + k])) * fold;
                    assert!(
                        err.abs() <= 0.5 * step * (1.0 + 1e-6) + 1e-6 * fold,
                        "{precision:?} row {l} term {k}: {err:e} vs step {step:e}"
                    );
                }
            }
        }
        let bad = |edit: &dyn Fn(&mut SkipSpec)| {
            let mut s = spec.clone();
            edit(s.skip.as_mut().unwrap());
            encode(&s, Precision::F32).unwrap_err()
        };
        // Index 9 = forcing · (1 + play) is one past the forcing input.
        assert_eq!(
            bad(&|s| s.factors[3] = vec![0, 9]),
            Error::OutOfRange {
                field: "skip_factors",
                index: 10
            }
        );
        assert_eq!(
            bad(&|s| s.factors[3] = vec![0, 1, 2, 0]),
            Error::OutOfRange {
                field: "skip_factors",
                index: 9
            }
        );
        assert_eq!(
            bad(&|s| s.w[7] = f32::NAN),
            Error::NonFinite {
                field: "w_skip",
                index: 7
            }
        );
        assert!(matches!(
            bad(&|s| {
                s.w.pop();
            }),
            Error::BadLength {
                field: "w_skip",
                ..
            }
        ));
        assert_eq!(
            bad(&|s| {
                s.factors.clear();
                s.w.clear();
            }),
            Error::InvalidDimension {
                field: "skip_terms",
                value: 0
            }
        );
    }

    #[test]
    fn a_fixed_point_play_mix_is_folded_with_each_operators_range_and_decodes_back() {
        // Each operator o gets R_o = Σ_k |w[o][k]| · R_k (R_k = 8 here), Q15 weights
        // m_q = round(w · R_k / R_o · 2¹⁵), threshold round(r / R_o · 2¹⁵), w_ih column w · R_o
        // and skip factor R_o. Checked on the raw integers, and on decode, which gives each
        // mixed operator in the engine's unit u_o / R_o (the file keeps no R_o): the spec's
        // operator divided by R_o.
        let (f, np) = (3, 2);
        let spec = ModelSpec::random_with_play(17, ODD, np, true)
            .with_random_skip(4, true)
            .with_random_play_mix(5);
        let mix = spec.play.as_ref().unwrap().mix.clone().unwrap();
        let thresholds = spec.play.as_ref().unwrap().thresholds.clone();
        let r_o: Vec<f64> = mix
            .chunks(f)
            .map(|row| row.iter().map(|w| 8.0 * f64::from(*w).abs()).sum())
            .collect();
        for precision in [Precision::Fixed16, Precision::Fixed8] {
            let file = encode(&spec, precision).unwrap();
            let raw = crate::decode_fixed(&file).unwrap();
            let (back, _) = decode(&file).unwrap();
            let bp = back.play.as_ref().unwrap();
            let back_mix = bp.mix.clone().unwrap();
            assert_eq!(raw.play_mix.len(), f * np * f);
            for o in 0..f * np {
                let row = &mix[o * f..(o + 1) * f];
                let m = &raw.play_mix[o * f..(o + 1) * f];
                for k in 0..f {
                    let want = round_half(f64::from(row[k]) * 8.0 / r_o[o] * 32768.0);
                    assert_eq!(f64::from(m[k]), want, "{precision:?} op {o} weight {k}");
                    // decode: m_q / (2¹⁵ · R_k), the spec's w / R_o to half a Q15 step / R_k.
                    let got = f64::from(back_mix[o * f + k]);
                    assert!((got - f64::from(m[k]) / (32768.0 * 8.0)).abs() <= 1e-6 * got.abs());
                    let w = f64::from(row[k]) / r_o[o];
                    assert!((got - w).abs() <= 0.5 / 32768.0 / 8.0 * (1.0 + 1e-6) + 1e-9);
                }
                let t = round_half(f64::from(thresholds[o]) / r_o[o] * 32768.0);
                assert_eq!(f64::from(raw.play_thresholds[o]), t, "{precision:?} op {o}");
                let tb = f64::from(bp.thresholds[o]);
                assert!((tb - t / 32768.0).abs() <= 1e-7, "{tb} {t}");
                // Play column o of every gate row: q · 2^e within half a step of w · R_o, and
                // decode returns q · 2^e.
                let ni = f * (1 + np) + 5;
                for r in 0..4 * 7 {
                    let step = 2f64.powi(i32::from(raw.e_gate[r]));
                    let folded = f64::from(spec.w_ih[r * ni + f + o]) * r_o[o];
                    let q = f64::from(raw.w_ih[r * ni + f + o]) * step;
                    assert!((q - folded).abs() <= 0.5 * step * (1.0 + 1e-9), "row {r}");
                    let qb = f64::from(back.w_ih[r * ni + f + o]);
                    assert!((qb - q).abs() <= 1e-6 * q.abs(), "row {r}: {qb} {q}");
                }
            }
            // The rest inputs stay per channel, in s / R.
            for c in 0..f {
                let rest = f64::from(spec.play.as_ref().unwrap().rest[c]);
                assert!((f64::from(bp.rest[c]) - rest).abs() <= 0.5 * 8.0 / 32768.0 + 1e-6);
            }
            // The skip's play factors are folded with R_o: q · 2^e within half a step of
            // w · latent_scale · Π R, and decode returns the weight of the operators in their
            // unit, w · Π_{play factors} R_o.
            let raw_skip = crate::decode_fixed_skip(&file).unwrap().unwrap();
            let (a, b) = (spec.skip.as_ref().unwrap(), back.skip.as_ref().unwrap());
            let t = a.terms();
            for l in 0..5 {
                let step = 2f64.powi(i32::from(raw_skip.e[l]));
                let ls = f64::from(spec.latent_scale[l]);
                for (k, fs) in a.factors.iter().enumerate() {
                    let range = |q: usize| if q < f { 8.0 } else { r_o[q - f] };
                    let fold: f64 = fs.iter().map(|&q| range(q)).product::<f64>() * ls;
                    let q = f64::from(raw_skip.w[l * t + k]) * step;
                    let err = f64::from(a.w[l * t + k]) * fold - q;
                    assert!(
                        err.abs() <= 0.5 * step * (1.0 + 1e-6) + 1e-6 * fold,
                        "{precision:?} row {l} term {k}: {err:e} vs step {step:e}"
                    );
                    let unit: f64 = fs
                        .iter()
                        .filter(|&&q| q >= f)
                        .map(|&q| r_o[q - f])
                        .product();
                    let want = f64::from(a.w[l * t + k]) * unit;
                    let got = f64::from(b.w[l * t + k]);
                    let tol =
                        0.5 * step / (ls * 8f64.powi(fs.iter().filter(|&&q| q < f).count() as i32));
                    assert!((got - want).abs() <= tol * (1.0 + 1e-6) + 1e-6 * want.abs());
                }
            }
        }
    }

    /// `round`, halves away from zero (f64).
    fn round_half(x: f64) -> f64 {
        if x >= 0.0 {
            (x + 0.5).floor()
        } else {
            -((-x + 0.5).floor())
        }
    }

    #[test]
    fn fits_says_what_encode_does_in_every_precision() {
        let all = [
            Precision::F32,
            Precision::Int8,
            Precision::Fixed16,
            Precision::Fixed8,
        ];
        let base = ModelSpec::random_with_play(3, ODD, 2, true).with_random_skip(3, true);
        let mut specs = vec![base.clone(), base.clone().with_random_play_mix(3)];
        // Refusals of every kind: a length, a name, a non-finite weight, a negative threshold,
        // a layer too large for any exponent (fixed point only), a skip too large for its
        // exponent (fixed point only).
        let edits: [&dyn Fn(&mut ModelSpec); 6] = [
            &|s| {
                s.w_hh.pop();
            },
            &|s| s.dof_names[0] = "x 1".into(),
            &|s| s.w_dec2[3] = f32::INFINITY,
            &|s| s.play.as_mut().unwrap().thresholds[1] = -1.0,
            &|s| s.w_head[2] = 1.0e12,
            &|s| s.skip.as_mut().unwrap().w[0] = 1.0e9,
        ];
        for edit in edits {
            let mut s = base.clone().with_random_play_mix(3);
            edit(&mut s);
            specs.push(s);
        }
        let mut fixed_only = 0;
        for (i, spec) in specs.iter().enumerate() {
            for p in all {
                let fits = spec.fits(p);
                match encode(spec, p) {
                    Ok(_) => assert_eq!(fits, Ok(()), "spec {i} {p:?}"),
                    Err(e) => assert_eq!(fits, Err(e), "spec {i} {p:?}"),
                }
            }
            if spec.fits(Precision::Int8).is_ok() && spec.fits(Precision::Fixed8).is_err() {
                fixed_only += 1;
            }
            // With measured ranges: a wrong count of ranges is refused by name in fixed point.
            assert_eq!(
                spec.fits_with_forcing_range(Precision::Fixed16, &[3.0; 2])
                    .is_ok(),
                encode_with_forcing_range(spec, Precision::Fixed16, &[3.0; 2]).is_ok()
            );
        }
        assert_eq!(fixed_only, 2, "the two quantiser refusals");
        for p in all {
            assert_eq!(specs[1].fits(p), Ok(()), "a mixed model fits {p:?}");
        }
        assert_eq!(
            specs[0].fits_with_forcing_range(Precision::Fixed8, &[3.0; 2]),
            Err(Error::BadLength {
                field: "forcing_range",
                expected: 3,
                found: 2
            })
        );
        assert_eq!(
            specs[0].fits_with_forcing_range(Precision::Int8, &[3.0; 2]),
            Ok(()),
            "f32 and int8 ignore the ranges"
        );
    }

    #[test]
    fn an_all_zero_row_quantises_to_zeros_with_scale_one() {
        let (q, s) = quantise(&[0.0, 0.0, 1.0, -0.5], 2);
        assert_eq!(q, vec![0, 0, 127, (-64i8) as u8]);
        assert_eq!(s, vec![1.0, 1.0 / 127.0]);
    }

    #[test]
    fn encode_rejects_inconsistent_specs() {
        let mut spec = ModelSpec::random(1, Dims::STUDY);
        spec.w_hh.pop();
        assert_eq!(
            encode(&spec, Precision::F32).unwrap_err(),
            Error::BadLength {
                field: "w_hh",
                expected: 8100,
                found: 8099
            }
        );
        let mut spec = ModelSpec::random(1, Dims::STUDY);
        spec.output_scale[3] = -1.0;
        assert_eq!(
            encode(&spec, Precision::Int8).unwrap_err(),
            Error::NonPositiveScale {
                field: "output_scale",
                index: 3
            }
        );
        let mut spec = ModelSpec::random(1, Dims::STUDY);
        spec.dof_names[0] = "x 1".into();
        assert!(matches!(
            encode(&spec, Precision::F32).unwrap_err(),
            Error::BadDofNames { .. }
        ));
        let mut spec = ModelSpec::random(1, Dims::STUDY);
        spec.w_dec2[7] = f32::NAN;
        assert_eq!(
            encode(&spec, Precision::F32).unwrap_err(),
            Error::NonFinite {
                field: "w_dec2",
                index: 7
            }
        );
    }

    #[test]
    fn file_sizes_of_the_study_architecture() {
        // Closed form: 13 812 weights (w_ih 1440, w_hh 8100, head 180, dec1 248, dec2 3844);
        // 452 f32 vector entries (forcing 2·4, latent 2·4, output 2·62, z_init 4, biases
        // 180 + 4 + 62 + 62); 229 name bytes (x1..x9, y1..y9: 2 each, x10..x31, y10..y31: 3 each,
        // 61 separators); for int8 also 488 row scales (180 + 180 + 4 + 62 + 62 rows).
        // Overhead: 17 header bytes (magic 4, version 1, precision 1, dims 5, activations 2,
        // dt 4), 4 CRC bytes, the varint lengths of the names and the 21 data strings (34 bytes
        // for f32, 37 for int8, whose row-scale strings are non-empty), one pad-length byte per
        // blob (21) and 0–3 pad bytes per blob.
        let spec = ModelSpec::random(0, Dims::STUDY);
        let f = encode(&spec, Precision::F32).unwrap().len();
        let q = encode(&spec, Precision::Int8).unwrap().len();
        let f_min = 4 * (13_812 + 452) + 229 + 17 + 4 + 34 + 24;
        let q_min = 13_812 + 4 * (452 + 488) + 229 + 17 + 4 + 37 + 24;
        assert!(
            (f_min..=f_min + 3 * 24).contains(&f),
            "f32 study file: {f} bytes"
        );
        assert!(
            (q_min..=q_min + 3 * 24).contains(&q),
            "int8 study file: {q} bytes"
        );
        assert!(q <= 20 * 1024, "int8 study file: {q} bytes");
        // An inertia correction adds 62 · 4 f32 (992 B), a pad-length byte, 0–3 pad bytes and
        // a 2-byte varint length, in every precision, after the version-5 mix field (empty
        // here: 2–5 bytes).
        let with = spec.clone().with_random_inertia(0);
        for (p, n) in [(Precision::F32, f), (Precision::Int8, q)] {
            let m = encode(&with, p).unwrap().len();
            assert!((n + 997..=n + 1003).contains(&m), "{p:?}: {m} vs {n}");
        }
    }
}
