//! Model file format v6 (v1 to v5 still read): the serde types that *are* the file, the CRC, and the checks of single
//! wire arrays (length, alignment, finiteness, positivity) that the parser (`load`) applies.
//!
//! Byte-level description for other writers: `rom-infer/FORMAT.md`. In short, a file is
//! `postcard(ModelFile) ‖ crc32_le`, where every vector and matrix is a `WireBlob`: a postcard
//! byte string of 0–3 padding bytes followed by a byte string of little-endian `f32` or `i8`
//! values that starts at a file offset divisible by 4. A 4-byte-aligned file thus holds its f32
//! arrays aligned, and a loaded model uses them in place as `&[f32]` (weights stay in flash and
//! are read with single `VLDR`s instead of byte loads).

use serde::{Deserialize, Serialize};

use crate::error::Error;

/// The first four bytes of every model file.
pub const MAGIC: [u8; 4] = *b"SSIR";
/// The format version this build writes; it reads every version from [`OLDEST_VERSION`] to this.
/// Version 2 added the fixed-point precisions and the [`Precision::Fixed16`]/[`Precision::Fixed8`]
/// gains after the last layer (empty for f32 and int8); version 3 the optional play operators on
/// the scaled forcing and the optional training envelope of the forcing (FORMAT.md, fields 26a–26c);
/// version 4 the optional latent skip (field 26d) and, in the fixed-point precisions, exponents of
/// `lstm.w_hh`'s own; version 5 the optional mixing matrix of the play operators (field 26e), so
/// that each operator reads a linear combination of the scaled forcing; version 6 the optional
/// inertia correction of the output (field 26f). A file without a mix is written as version 4
/// ([`MIX_VERSION`] only when there is one, [`INERTIA_VERSION`] only with an inertia
/// correction), so it stays byte for byte what earlier builds wrote.
pub const FORMAT_VERSION: u16 = 6;
/// The first format version with the play operators' mixing matrix (field 26e); the writer uses
/// it only for a model that has one.
pub const MIX_VERSION: u16 = 5;
/// The first format version with the inertia correction of the output (field 26f); the writer
/// uses it only for a model that has one.
pub const INERTIA_VERSION: u16 = 6;
/// The oldest format version this build reads (version 1: f32 and int8 files without the
/// version-2 gains; they load and run exactly as before).
pub const OLDEST_VERSION: u16 = 1;
/// Bytes of the trailing CRC-32.
pub(crate) const CRC_LEN: usize = 4;

/// CRC-32/ISO-HDLC (the zlib, PNG and Python `zlib.crc32` checksum), bitwise so no table
/// sits in flash; it runs once per load.
const CRC32: crc::Crc<u32, crc::NoTable> =
    crc::Crc::<u32, crc::NoTable>::new(&crc::CRC_32_ISO_HDLC);

/// CRC-32 as stored in the last four bytes of a model file (same value as Python's
/// `zlib.crc32`).
///
/// ```
/// assert_eq!(rom_infer::crc32(b"123456789"), 0xcbf4_3926);
/// ```
pub fn crc32(bytes: &[u8]) -> u32 {
    CRC32.checksum(bytes)
}

/// Forces 4-byte alignment on what it wraps, so a model file embedded with `include_bytes!` (whose
/// bytes have alignment 1) can be used in place:
///
/// ```text
/// static MODEL: &rom_infer::Aligned<[u8]> =
///     &rom_infer::Aligned(*include_bytes!("model.postcard"));
/// let model = rom_infer::StudyModel::from_bytes(&MODEL.0)?;
/// ```
///
/// ```
/// static BYTES: &rom_infer::Aligned<[u8]> = &rom_infer::Aligned([1, 2, 3, 4, 5]);
/// assert_eq!(BYTES.0.as_ptr() as usize % 4, 0);
/// assert_eq!(&BYTES.0, &[1, 2, 3, 4, 5]);
/// ```
#[repr(C, align(4))]
pub struct Aligned<B: ?Sized>(pub B);

/// Numeric precision of the weights and, for the fixed-point precisions, of the arithmetic.
#[non_exhaustive]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Precision {
    /// Weights as little-endian IEEE-754 f32, f32 arithmetic (wire tag 0).
    F32,
    /// Weights as i8 with one f32 scale per output row, `w[r][k] = scale[r] · q[r][k]`; biases,
    /// activations and arithmetic f32 (wire tag 1).
    Int8,
    /// Fixed point: weights i16 with one power-of-two exponent per row, activations i16 (Q15),
    /// i32 accumulators that provably cannot overflow, integer σ and tanh (wire tag 2; format
    /// version 2).
    Fixed16,
    /// Fixed point as [`Precision::Fixed16`] with i8 weights: half the weight bytes, coarser
    /// weights (wire tag 3; format version 2).
    Fixed8,
}

impl Precision {
    /// Whether the file runs on the integer engine.
    pub fn is_fixed(self) -> bool {
        matches!(self, Precision::Fixed16 | Precision::Fixed8)
    }
}

/// Activation of a decoder layer. v1 accepts only the architecture of docs/rom-math.md:
/// `dec1` tanh, `dec2` identity; the field exists so a later version can add others.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Activation {
    /// `y = x` (wire tag 0).
    Identity,
    /// `y = tanh(x)` (wire tag 1).
    Tanh,
}

/// Layer sizes of a model (see docs/rom-math.md, "Sizes").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Dims {
    /// Forcing channels (`FORCING`).
    pub forcing: u32,
    /// Latent variables (`LATENT`).
    pub latent: u32,
    /// LSTM cells (`HIDDEN`).
    pub hidden: u32,
    /// Decoder hidden width (`DEC_HIDDEN`).
    pub dec_hidden: u32,
    /// Output DOFs (`OUTPUT`).
    pub output: u32,
}

impl Dims {
    /// The study's architecture: 4 forcing channels, 4 latent, 45 LSTM cells, decoder
    /// 4 → 62 (tanh) → 62 (linear).
    pub const STUDY: Dims = Dims {
        forcing: 4,
        latent: 4,
        hidden: 45,
        dec_hidden: 62,
        output: 62,
    };

    /// The sizes as `usize`, in the order forcing, latent, hidden, dec_hidden, output.
    pub(crate) fn usizes(&self) -> [(&'static str, usize); 5] {
        [
            ("forcing", self.forcing as usize),
            ("latent", self.latent as usize),
            ("hidden", self.hidden as usize),
            ("dec_hidden", self.dec_hidden as usize),
            ("output", self.output as usize),
        ]
    }
}

/// One array on the wire: `pad` (0–3 bytes, zero) makes `data` start at a file offset that is
/// a multiple of 4; `data` holds the values (LE f32, or i8).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub(crate) struct WireBlob<'a> {
    pub pad: &'a [u8],
    pub data: &'a [u8],
}

/// One weight matrix on the wire: `values` holds `rows × cols` row-major `[out][in]` entries
/// (4-byte LE f32 each, or 1-byte i8 each for [`Precision::Int8`]); `row_scales` holds one LE f32
/// per row for int8 and is empty for f32.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub(crate) struct WireMatrix<'a> {
    #[serde(borrow)]
    pub values: WireBlob<'a>,
    #[serde(borrow)]
    pub row_scales: WireBlob<'a>,
}

/// A dense layer on the wire: weight `w` `[out][in]` and bias `b` (`out` LE f32).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub(crate) struct WireDense<'a> {
    #[serde(borrow)]
    pub w: WireMatrix<'a>,
    #[serde(borrow)]
    pub b: WireBlob<'a>,
}

/// The LSTM on the wire, PyTorch names and gate order (i, f, g, o row blocks).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub(crate) struct WireLstm<'a> {
    #[serde(borrow)]
    pub w_ih: WireMatrix<'a>,
    #[serde(borrow)]
    pub w_hh: WireMatrix<'a>,
    #[serde(borrow)]
    pub b: WireBlob<'a>,
}

/// The whole file except the trailing CRC, field order = wire order.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub(crate) struct ModelFile<'a> {
    pub magic: [u8; 4],
    pub version: u16,
    pub precision: Precision,
    pub dims: Dims,
    /// Activations of `dec1` and `dec2`.
    pub dec_activations: [Activation; 2],
    pub dt_s: f32,
    /// `OUTPUT` names separated by `\n`.
    pub dof_names: &'a str,
    #[serde(borrow)]
    pub forcing_offset: WireBlob<'a>,
    #[serde(borrow)]
    pub forcing_scale: WireBlob<'a>,
    #[serde(borrow)]
    pub latent_offset: WireBlob<'a>,
    #[serde(borrow)]
    pub latent_scale: WireBlob<'a>,
    #[serde(borrow)]
    pub output_offset: WireBlob<'a>,
    #[serde(borrow)]
    pub output_scale: WireBlob<'a>,
    #[serde(borrow)]
    pub z_init: WireBlob<'a>,
    #[serde(borrow)]
    pub lstm: WireLstm<'a>,
    #[serde(borrow)]
    pub head: WireDense<'a>,
    #[serde(borrow)]
    pub dec1: WireDense<'a>,
    #[serde(borrow)]
    pub dec2: WireDense<'a>,
}

/// The version-2 fields after `dec2`: the two ends of the fixed-point engine, empty blobs for
/// f32 and int8 files.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub(crate) struct Extension<'a> {
    /// `F` f32: `2¹⁵ / (forcing_scale · R)`.
    #[serde(borrow)]
    pub forcing_gain: WireBlob<'a>,
    /// `O` f32: `2^(e_dec2 − 15) · output_scale`.
    #[serde(borrow)]
    pub output_gain: WireBlob<'a>,
}

/// The version-3 fields after the version-2 gains: the play stage (count `play` per forcing
/// channel, 0 for none, then thresholds `[forcing][play]` and rest inputs `[forcing]`, both empty
/// without a play stage) and the optional training envelope.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub(crate) struct Extension3<'a> {
    /// Play operators per forcing channel (`P`).
    pub play: u32,
    /// `F · P` thresholds, channel-major: f32 scaled units (f32, int8), i32 Q15 units of the
    /// scaled forcing over its range (fixed point).
    #[serde(borrow)]
    pub play_thresholds: WireBlob<'a>,
    /// `F` rest inputs, the operators' start state, in the units of the thresholds.
    #[serde(borrow)]
    pub play_rest: WireBlob<'a>,
    /// The training envelope of the scaled forcing, if the model has one.
    #[serde(borrow)]
    pub envelope: Option<WireEnvelope<'a>>,
}

/// The training envelope on the wire, in scaled forcing units: inside ⇔
/// `√((s − μ)ᵀ Σ⁻¹ (s − μ)) ≤ limit` and `min ≤ s ≤ max` per channel.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub(crate) struct WireEnvelope<'a> {
    /// Largest Mahalanobis distance inside (≥ 0).
    pub limit: f32,
    /// `F` f32, the mean `μ`.
    #[serde(borrow)]
    pub mean: WireBlob<'a>,
    /// `F × F` f32 row-major, `Σ⁻¹`.
    #[serde(borrow)]
    pub inv_cov: WireBlob<'a>,
    /// `F` f32 per-channel minimum.
    #[serde(borrow)]
    pub min: WireBlob<'a>,
    /// `F` f32 per-channel maximum (≥ `min`).
    #[serde(borrow)]
    pub max: WireBlob<'a>,
}

/// The factor index that marks "no factor" in a latent-skip term (a term has at most
/// [`SKIP_FACTORS`] factors; fewer are padded with this at the end).
pub const SKIP_NO_FACTOR: u16 = u16::MAX;
/// Factor slots per latent-skip term: products of at most three forcing-input entries.
pub const SKIP_FACTORS: usize = 3;
/// Largest number of latent-skip terms a file may declare: above the 515 terms of a cubic map
/// with play products, and small enough that `latent · terms · 4` bytes cannot overflow a
/// 32-bit `usize` for any latent size.
pub const MAX_SKIP_TERMS: usize = 8192;

/// The version-4 field after the version-3 ones: the optional latent skip
/// (docs/rom-math.md, "Latent skip"). `terms` = 0: no skip, both blobs and the matrix empty.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub(crate) struct Extension4<'a> {
    /// Terms `T` (0 = none).
    pub skip_terms: u32,
    /// `T × 3` u16 LE factor indices into the LSTM's forcing input `[s ; y]`, each term's
    /// indices first, [`SKIP_NO_FACTOR`] after them.
    #[serde(borrow)]
    pub skip_factors: WireBlob<'a>,
    /// `[latent][T]` weights in the file's precision (fixed point: sharing the head rows'
    /// exponents, row scales empty).
    #[serde(borrow)]
    pub skip_w: WireMatrix<'a>,
}

/// The version-5 field after the version-4 skip: the play operators' mixing matrix.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub(crate) struct Extension5<'a> {
    /// `F · P` rows of `F` weights (operator `o = c · P + j`, then its weight on each scaled
    /// forcing channel): f32 in f32 and int8 files, i32 Q15 `round(w · R_k / R_o · 2¹⁵)` in
    /// fixed point; or empty: operator `(c, j)` reads `s_c`.
    #[serde(borrow)]
    pub play_mix: WireBlob<'a>,
}

/// The version-6 field after the version-5 play mix: the quasi-static inertia correction.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub(crate) struct Extension6<'a> {
    /// `[output][forcing]` f32 weights on the second difference of the scaled forcing, metres
    /// per scaled unit, in every precision; or empty: no correction.
    #[serde(borrow)]
    pub inertia: WireBlob<'a>,
}

/// A length-checked, aligned array of little-endian `T` borrowed from a file: `len` values,
/// so exactly `len · size_of::<T>()` bytes.
fn array<'a, T: bytemuck::Pod>(
    field: &'static str,
    bytes: &'a [u8],
    len: usize,
) -> Result<&'a [T], Error> {
    let expected = len
        .checked_mul(core::mem::size_of::<T>())
        .ok_or(Error::InvalidDimension { field, value: len })?;
    if bytes.len() != expected {
        return Err(Error::BadLength {
            field,
            expected,
            found: bytes.len(),
        });
    }
    if bytes.is_empty() {
        // An absent field (a version-1 or -2 file's play stage) has no address to align.
        return Ok(&[]);
    }
    bytemuck::try_cast_slice(bytes).map_err(|_| Error::Misaligned { field })
}

/// A validated f32 array borrowed from a model file: [`array`] and every value finite.
pub(crate) fn f32s<'a>(
    field: &'static str,
    bytes: &'a [u8],
    len: usize,
) -> Result<&'a [f32], Error> {
    let v: &[f32] = array(field, bytes, len)?;
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(Error::NonFinite { field, index }),
        None => Ok(v),
    }
}

/// A length-checked, aligned array of 4-byte little-endian integers (i32) borrowed from a file.
pub(crate) fn i32s<'a>(
    field: &'static str,
    bytes: &'a [u8],
    len: usize,
) -> Result<&'a [i32], Error> {
    array(field, bytes, len)
}

/// A length-checked, aligned array of 2-byte little-endian i16 borrowed from a file.
pub(crate) fn i16s<'a>(
    field: &'static str,
    bytes: &'a [u8],
    len: usize,
) -> Result<&'a [i16], Error> {
    array(field, bytes, len)
}

/// A length-checked, aligned array of 2-byte little-endian u16 borrowed from a file.
pub(crate) fn u16s<'a>(
    field: &'static str,
    bytes: &'a [u8],
    len: usize,
) -> Result<&'a [u16], Error> {
    array(field, bytes, len)
}

/// A length-checked array of i8 borrowed from a file.
pub(crate) fn i8s<'a>(field: &'static str, bytes: &'a [u8], len: usize) -> Result<&'a [i8], Error> {
    array(field, bytes, len)
}

/// Fails with [`Error::NonPositiveScale`] unless every entry is > 0.
pub(crate) fn check_positive(field: &'static str, v: &[f32]) -> Result<(), Error> {
    match v.iter().position(|&x| x <= 0.0) {
        Some(index) => Err(Error::NonPositiveScale { field, index }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn misaligned_or_short_arrays_are_rejected() {
        let buf = [0u32; 3];
        let bytes: &[u8] = bytemuck::cast_slice(&buf);
        assert!(f32s("v", &bytes[..8], 2).is_ok());
        assert_eq!(
            f32s("v", &bytes[1..9], 2),
            Err(Error::Misaligned { field: "v" })
        );
        assert_eq!(
            f32s("v", &bytes[..7], 2),
            Err(Error::BadLength {
                field: "v",
                expected: 8,
                found: 7
            })
        );
    }
}
