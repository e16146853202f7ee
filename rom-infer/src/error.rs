//! The one error type of rom-infer: everything that can go wrong when reading (or, with `std`,
//! writing) a model file. The runtime step itself cannot fail.

use core::fmt;

/// Why a model file was rejected (or, with feature `std`, why a `ModelSpec` could not
/// be encoded).
///
/// Every variant carries only `&'static str` and numbers, so the type is `Copy` and needs no
/// allocator.
#[non_exhaustive]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Error {
    /// The byte string is shorter than the smallest possible model file.
    Truncated {
        /// Length of the byte string.
        len: usize,
        /// Smallest length that could be a model file.
        min: usize,
    },
    /// The byte string does not start with the magic bytes `SSIR`.
    BadMagic,
    /// The format version is not one this build reads (it reads
    /// [`crate::format::OLDEST_VERSION`]`..=supported`).
    UnsupportedVersion {
        /// Version found in the file.
        found: u16,
        /// Newest version this build reads.
        supported: u16,
    },
    /// The precision tag needs a newer format version than the file's (the fixed-point
    /// precisions exist from version 2 on).
    PrecisionNeedsVersion {
        /// Version found in the file.
        version: u16,
        /// First version with this precision.
        needs: u16,
    },
    /// A fixed-point row could overflow its i32 accumulator: `Σ_k |q[r][k]| · 2¹⁵ + |b[r]|`
    /// exceeds 2³¹ − 1.
    AccumulatorOverflow {
        /// Layer (`gates`, `w_head`, `w_dec1`, `w_dec2`).
        field: &'static str,
        /// Row.
        row: usize,
    },
    /// The CRC-32 in the last four bytes does not match the bytes before it.
    CrcMismatch {
        /// CRC-32 stored in the file.
        stored: u32,
        /// CRC-32 computed over the file.
        computed: u32,
    },
    /// postcard could not decode the body (the text names postcard's error kind).
    Decode(&'static str),
    /// An array (or, as `file`, the byte string itself) does not start at a 4-byte-aligned
    /// address: embed the file with [`crate::Aligned`], and writers must pad as FORMAT.md says.
    Misaligned {
        /// Array name, or `file`.
        field: &'static str,
    },
    /// The body decoded but was followed by this many unread bytes before the CRC.
    TrailingBytes(usize),
    /// A dimension is zero or so large that the weight sizes overflow.
    InvalidDimension {
        /// Dimension name (`forcing`, `latent`, `hidden`, `dec_hidden`, `output`).
        field: &'static str,
        /// Value found.
        value: usize,
    },
    /// A dimension differs from the size the [`crate::Model`] type was compiled for.
    DimensionMismatch {
        /// Dimension name (`forcing`, `latent`, `hidden`, `dec_hidden`, `output`).
        field: &'static str,
        /// Compiled size.
        expected: usize,
        /// Size in the file.
        found: usize,
    },
    /// An array has the wrong length (in bytes in a file, in elements in a `ModelSpec`).
    BadLength {
        /// Array name, as in docs/rom-math.md (`w_ih`, `forcing_scale`, ...).
        field: &'static str,
        /// Length implied by the dimensions and precision.
        expected: usize,
        /// Length found.
        found: usize,
    },
    /// A value is NaN or infinite.
    NonFinite {
        /// Array name.
        field: &'static str,
        /// Element index (row-major for matrices).
        index: usize,
    },
    /// A scale (normalisation scale, int8 row scale, fixed-point gain or the sample period) is
    /// not > 0.
    NonPositiveScale {
        /// Array name (`dt_s` for the sample period).
        field: &'static str,
        /// Element index.
        index: usize,
    },
    /// A value lies outside its allowed range (`z_init` must lie in [−1, 1], the tanh range).
    OutOfRange {
        /// Array name.
        field: &'static str,
        /// Element index.
        index: usize,
    },
    /// A decoder layer's activation is not the one docs/rom-math.md prescribes
    /// (tanh for the hidden layer, identity for the output layer).
    UnsupportedActivation {
        /// Layer name (`dec1`, `dec2`).
        layer: &'static str,
    },
    /// The DOF name list is malformed.
    BadDofNames {
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The encoder could not serialise the file (postcard's error kind); with feature `std` only.
    Encode(&'static str),
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::Truncated { len, min } => {
                write!(f, "model file truncated: {len} bytes, at least {min} needed")
            }
            Error::BadMagic => f.write_str("not a rom-infer model file (magic bytes `SSIR` missing)"),
            Error::UnsupportedVersion { found, supported } => write!(
                f,
                "model file format version {found} is not supported (this build reads versions {} to {supported})",
                crate::format::OLDEST_VERSION
            ),
            Error::PrecisionNeedsVersion { version, needs } => write!(
                f,
                "model file of format version {version} names a precision that needs version {needs}"
            ),
            Error::AccumulatorOverflow { field, row } => write!(
                f,
                "`{field}` row {row} could overflow the 32-bit accumulator (sum of |weights| · 2^15 + |bias| > 2^31 - 1)"
            ),
            Error::CrcMismatch { stored, computed } => write!(
                f,
                "model file corrupted: CRC-32 stored {stored:#010x}, computed {computed:#010x}"
            ),
            Error::Decode(kind) => write!(f, "model file body does not decode: {kind}"),
            Error::Misaligned { field } => write!(
                f,
                "`{field}` is not 4-byte aligned (embed the model with `rom_infer::Aligned`)"
            ),
            Error::TrailingBytes(n) => {
                write!(f, "model file has {n} unexpected bytes between body and CRC")
            }
            Error::InvalidDimension { field, value } => {
                write!(f, "dimension `{field}` = {value} is zero or too large")
            }
            Error::DimensionMismatch {
                field,
                expected,
                found,
            } => write!(
                f,
                "dimension `{field}` is {found} in the file but the model type is compiled for {expected}"
            ),
            Error::BadLength {
                field,
                expected,
                found,
            } => write!(f, "`{field}` has length {found}, expected {expected}"),
            Error::NonFinite { field, index } => {
                write!(f, "`{field}`[{index}] is not finite")
            }
            Error::NonPositiveScale { field, index } => {
                write!(f, "scale `{field}`[{index}] is not strictly positive")
            }
            Error::OutOfRange { field, index } => {
                write!(f, "`{field}`[{index}] lies outside its allowed range")
            }
            Error::UnsupportedActivation { layer } => {
                write!(f, "layer `{layer}` has an activation this runtime does not implement")
            }
            Error::BadDofNames { reason } => write!(f, "DOF names: {reason}"),
            Error::Encode(kind) => write!(f, "model file could not be serialised: {kind}"),
        }
    }
}

impl core::error::Error for Error {}

/// A `'static` description of a postcard error, so [`Error`] stays `Copy` and allocation-free.
pub(crate) fn postcard_kind(e: postcard::Error) -> &'static str {
    use postcard::Error as P;
    match e {
        P::DeserializeUnexpectedEnd => "unexpected end of data",
        P::DeserializeBadVarint => "bad varint",
        P::DeserializeBadBool => "bad bool",
        P::DeserializeBadChar => "bad char",
        P::DeserializeBadUtf8 => "invalid UTF-8",
        P::DeserializeBadOption => "bad option tag",
        P::DeserializeBadEnum => "unknown enum variant",
        P::DeserializeBadEncoding => "bad encoding",
        P::SerializeBufferFull => "buffer full",
        P::SerdeDeCustom => "invalid value",
        P::SerdeSerCustom => "value not serialisable",
        _ => "postcard error",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_names_the_field_and_numbers() {
        let e = Error::BadLength {
            field: "w_hh",
            expected: 32400,
            found: 12,
        };
        assert_eq!(e.to_string(), "`w_hh` has length 12, expected 32400");
        let e = Error::CrcMismatch {
            stored: 1,
            computed: 0xdead_beef,
        };
        assert_eq!(
            e.to_string(),
            "model file corrupted: CRC-32 stored 0x00000001, computed 0xdeadbeef"
        );
    }
}
