//! Status codes of the C API and their texts: one code per way a call can fail, so C firmware
//! can log or switch on the reason without string handling.

use core::ffi::{c_char, CStr};

use rom_infer::{EnvelopeStatus, Error, Precision};

/// Result of a C API call: `ROM_STATUS_OK` (0) or the reason for the failure.
///
/// Codes 1–19 are argument errors found by the C layer, 20–59 the model-file errors of
/// `rom_model_init` (one per `rom_infer::Error` variant, plus `ROM_STATUS_FILE_OTHER` for a
/// variant added to rom-infer after this version of the API). Values are stable: new codes
/// get new numbers.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RomStatus {
    /// Success.
    Ok = 0,
    /// A pointer argument is NULL.
    NullArgument = 1,
    /// A pointer argument is not aligned for its type: model or state storage not aligned to
    /// `ROM_MODEL_ALIGN` / `ROM_STATE_ALIGN`, or a `float` array not 4-byte aligned.
    MisalignedArgument = 2,
    /// Two arguments overlap in memory (for example the output array inside the state, or the
    /// model storage inside the model file).
    Overlap = 3,
    /// The model storage does not hold a model: `rom_model_init` was not called on it or
    /// failed.
    NotInitialised = 4,
    /// The state was never reset with `rom_state_reset`.
    StateNotReset = 5,
    /// A forcing value is NaN or infinite; the state is left unchanged.
    NonFiniteForcing = 6,
    /// A DOF index is not below `ROM_OUTPUTS`.
    IndexOutOfRange = 7,
    /// The caller's buffer is too short for the result (the buffer holds an empty string).
    BufferTooShort = 8,
    /// The model file does not start at a `ROM_FILE_ALIGN`-aligned address (place it with
    /// `__attribute__((aligned(4)))` or `.balign 4`).
    FileMisaligned = 9,
    /// The model file length exceeds the address space (`len` larger than `PTRDIFF_MAX`, or
    /// `file + len` wraps).
    FileTooLarge = 10,
    /// The state was reset for a model with another number of play operators than this one.
    StateModelMismatch = 11,
    /// The state storage given to `rom_state_reset` is smaller than the model's state (a
    /// model with more than 8 play operators per channel in a `rom_state_t` compiled with
    /// `ROM_INFER_STATE_P8`); the storage is not written.
    StateTooSmall = 12,
    /// The model file is shorter than the smallest possible file.
    FileTruncated = 20,
    /// The model file does not start with the magic bytes `SSIR`.
    FileBadMagic = 21,
    /// The model file's format version is not the one this library reads.
    FileUnsupportedVersion = 22,
    /// The model file's CRC-32 does not match its contents (corrupted file).
    FileCrcMismatch = 23,
    /// The model file's body does not decode.
    FileDecode = 24,
    /// An array inside the model file is not 4-byte aligned (a writer without the padding of
    /// FORMAT.md).
    FileMisalignedArray = 25,
    /// Unexpected bytes between the model file's body and its CRC.
    FileTrailingBytes = 26,
    /// A dimension in the model file is zero or too large.
    FileInvalidDimension = 27,
    /// The model file's dimensions differ from the study's (`ROM_FORCING`, `ROM_LATENT`,
    /// `ROM_HIDDEN`, `ROM_DEC_HIDDEN`, `ROM_OUTPUTS`).
    FileDimensionMismatch = 28,
    /// An array in the model file has the wrong length.
    FileBadLength = 29,
    /// A value in the model file is NaN or infinite.
    FileNonFinite = 30,
    /// A scale (normalisation, int8 row scale or the sample period) in the model file is not
    /// positive.
    FileNonPositiveScale = 31,
    /// A value in the model file lies outside its allowed range (`z_init` outside [-1, 1]).
    FileOutOfRange = 32,
    /// A decoder layer's activation in the model file is not the one this library implements.
    FileUnsupportedActivation = 33,
    /// The model file's DOF name list is malformed.
    FileBadDofNames = 34,
    /// The model-file encoder failed (host tools only; `rom_model_init` never returns it).
    FileEncode = 35,
    /// The model file was rejected for a reason this version of the C API does not name.
    FileOther = 36,
    /// The model file's format version predates its precision (a fixed-point precision in a
    /// version-1 file).
    FilePrecisionNeedsVersion = 37,
    /// A fixed-point row of the model file could overflow its 32-bit accumulator.
    FileAccumulatorOverflow = 38,
    /// The model file's number of play operators per channel is not one this library runs
    /// (0, 4, 8 or 32).
    FileUnsupportedPlayCount = 39,
}

impl RomStatus {
    /// Every status, in code order.
    pub(crate) const ALL: [RomStatus; 33] = [
        RomStatus::Ok,
        RomStatus::NullArgument,
        RomStatus::MisalignedArgument,
        RomStatus::Overlap,
        RomStatus::NotInitialised,
        RomStatus::StateNotReset,
        RomStatus::NonFiniteForcing,
        RomStatus::IndexOutOfRange,
        RomStatus::BufferTooShort,
        RomStatus::FileMisaligned,
        RomStatus::FileTooLarge,
        RomStatus::StateModelMismatch,
        RomStatus::StateTooSmall,
        RomStatus::FileTruncated,
        RomStatus::FileBadMagic,
        RomStatus::FileUnsupportedVersion,
        RomStatus::FileCrcMismatch,
        RomStatus::FileDecode,
        RomStatus::FileMisalignedArray,
        RomStatus::FileTrailingBytes,
        RomStatus::FileInvalidDimension,
        RomStatus::FileDimensionMismatch,
        RomStatus::FileBadLength,
        RomStatus::FileNonFinite,
        RomStatus::FileNonPositiveScale,
        RomStatus::FileOutOfRange,
        RomStatus::FileUnsupportedActivation,
        RomStatus::FileBadDofNames,
        RomStatus::FileEncode,
        RomStatus::FileOther,
        RomStatus::FilePrecisionNeedsVersion,
        RomStatus::FileAccumulatorOverflow,
        RomStatus::FileUnsupportedPlayCount,
    ];

    /// The status of a rejected model file. `Error` is non-exhaustive: a variant added to
    /// rom-infer later maps to [`RomStatus::FileOther`] instead of breaking this match.
    pub fn from_error(e: &Error) -> RomStatus {
        match e {
            Error::Truncated { .. } => RomStatus::FileTruncated,
            Error::BadMagic => RomStatus::FileBadMagic,
            Error::UnsupportedVersion { .. } => RomStatus::FileUnsupportedVersion,
            Error::CrcMismatch { .. } => RomStatus::FileCrcMismatch,
            Error::Decode(_) => RomStatus::FileDecode,
            // from_bytes names the byte string itself `file`; the C layer checks that case
            // before calling it, so this arm is for completeness.
            Error::Misaligned { field: "file" } => RomStatus::FileMisaligned,
            Error::Misaligned { .. } => RomStatus::FileMisalignedArray,
            Error::TrailingBytes(_) => RomStatus::FileTrailingBytes,
            Error::InvalidDimension { .. } => RomStatus::FileInvalidDimension,
            Error::DimensionMismatch { field: "play", .. } => RomStatus::FileUnsupportedPlayCount,
            Error::DimensionMismatch { .. } => RomStatus::FileDimensionMismatch,
            Error::BadLength { .. } => RomStatus::FileBadLength,
            Error::NonFinite { .. } => RomStatus::FileNonFinite,
            Error::NonPositiveScale { .. } => RomStatus::FileNonPositiveScale,
            Error::OutOfRange { .. } => RomStatus::FileOutOfRange,
            Error::UnsupportedActivation { .. } => RomStatus::FileUnsupportedActivation,
            Error::BadDofNames { .. } => RomStatus::FileBadDofNames,
            Error::Encode(_) => RomStatus::FileEncode,
            Error::PrecisionNeedsVersion { .. } => RomStatus::FilePrecisionNeedsVersion,
            Error::AccumulatorOverflow { .. } => RomStatus::FileAccumulatorOverflow,
            _ => RomStatus::FileOther,
        }
    }

    /// The status for a raw code received from C, `None` for a value that is not a code.
    pub fn from_code(code: i32) -> Option<RomStatus> {
        RomStatus::ALL.into_iter().find(|s| *s as i32 == code)
    }

    /// One line, NUL-terminated, naming the condition (and for file errors, what to check).
    pub fn text(self) -> &'static CStr {
        match self {
            RomStatus::Ok => c"ok",
            RomStatus::NullArgument => c"a pointer argument is NULL",
            RomStatus::MisalignedArgument => c"a pointer argument is not aligned for its type",
            RomStatus::Overlap => c"arguments overlap in memory",
            RomStatus::NotInitialised => {
                c"model not initialised (rom_model_init not called or failed)"
            }
            RomStatus::StateNotReset => c"state not reset (call rom_state_reset first)",
            RomStatus::NonFiniteForcing => c"forcing is NaN or infinite; state unchanged",
            RomStatus::IndexOutOfRange => c"DOF index out of range",
            RomStatus::BufferTooShort => c"buffer too short",
            RomStatus::FileMisaligned => c"model file is not 4-byte aligned",
            RomStatus::FileTooLarge => c"model file length exceeds the address space",
            RomStatus::StateModelMismatch => {
                c"state was reset for a model with another play operator count"
            }
            RomStatus::StateTooSmall => {
                c"state storage too small for this model (compiled with ROM_INFER_STATE_P8?)"
            }
            RomStatus::FileTruncated => c"model file truncated",
            RomStatus::FileBadMagic => c"not a rom-infer model file (magic bytes SSIR missing)",
            RomStatus::FileUnsupportedVersion => c"model file format version not supported",
            RomStatus::FileCrcMismatch => c"model file corrupted (CRC-32 mismatch)",
            RomStatus::FileDecode => c"model file body does not decode",
            RomStatus::FileMisalignedArray => {
                c"an array in the model file is not 4-byte aligned (writer without padding)"
            }
            RomStatus::FileTrailingBytes => c"model file has unexpected bytes before its CRC",
            RomStatus::FileInvalidDimension => c"model file dimension is zero or too large",
            RomStatus::FileDimensionMismatch => {
                c"model file dimensions differ from the study architecture"
            }
            RomStatus::FileBadLength => c"an array in the model file has the wrong length",
            RomStatus::FileNonFinite => c"a value in the model file is NaN or infinite",
            RomStatus::FileNonPositiveScale => c"a scale in the model file is not positive",
            RomStatus::FileOutOfRange => c"a value in the model file is out of its range",
            RomStatus::FileUnsupportedActivation => {
                c"model file uses an activation this library does not implement"
            }
            RomStatus::FileBadDofNames => c"model file DOF names are malformed",
            RomStatus::FileEncode => c"model file could not be encoded",
            RomStatus::FileOther => c"model file rejected (reason unknown to this C API version)",
            RomStatus::FilePrecisionNeedsVersion => {
                c"model file names a precision its format version does not have"
            }
            RomStatus::FileAccumulatorOverflow => {
                c"a fixed-point row in the model file could overflow its accumulator"
            }
            RomStatus::FileUnsupportedPlayCount => {
                c"model file play operator count is not 0, 4, 8 or 32"
            }
        }
    }
}

/// Where the last step's forcing lay relative to the model's training envelope, as
/// `rom_state_envelope` reports it: firmware flags the virtual sensor's output when it is
/// outside.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RomEnvelope {
    /// The model file has no envelope.
    None = 0,
    /// Inside the training envelope (also after a reset, before any step).
    Inside = 1,
    /// Outside the ellipsoid only (Mahalanobis distance above the limit).
    OutsideEllipsoid = 2,
    /// Outside the per-channel bounds only.
    OutsideBounds = 3,
    /// Outside both the ellipsoid and the bounds.
    OutsideBoth = 4,
}

impl RomEnvelope {
    /// The C value of a rom-infer envelope status.
    pub fn from_status(s: EnvelopeStatus) -> RomEnvelope {
        match s {
            EnvelopeStatus::NoEnvelope => RomEnvelope::None,
            EnvelopeStatus::Inside => RomEnvelope::Inside,
            EnvelopeStatus::Outside {
                ellipsoid: true,
                bounds: true,
            } => RomEnvelope::OutsideBoth,
            EnvelopeStatus::Outside {
                ellipsoid: true, ..
            } => RomEnvelope::OutsideEllipsoid,
            EnvelopeStatus::Outside { .. } => RomEnvelope::OutsideBounds,
        }
    }
}

/// Text for a code that is not a [`RomStatus`].
pub(crate) const UNKNOWN: &CStr = c"unknown status code";

/// [`RomStatus::text`] or [`UNKNOWN`] for a raw code, as a C string pointer.
pub(crate) fn text_of_code(code: i32) -> *const c_char {
    RomStatus::from_code(code)
        .map_or(UNKNOWN, RomStatus::text)
        .as_ptr()
}

/// Weight precision of a loaded model, as `rom_model_precision` reports it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RomPrecision {
    /// The model storage does not hold a model (NULL, misaligned or not initialised).
    None = 0,
    /// f32 weights.
    F32 = 1,
    /// int8 weights with one f32 scale per row.
    Int8 = 2,
    /// Fixed point: i16 weights with one power-of-two exponent per row, i16 activations.
    Fixed16 = 3,
    /// Fixed point with i8 weights, otherwise as `Fixed16`.
    Fixed8 = 4,
    /// A weight precision this version of the C API does not name.
    Other = 255,
}

impl RomPrecision {
    /// The C value of a rom-infer precision. `Precision` may gain variants: those map to
    /// [`RomPrecision::Other`].
    pub fn from_precision(p: Precision) -> RomPrecision {
        match p {
            Precision::F32 => RomPrecision::F32,
            Precision::Int8 => RomPrecision::Int8,
            Precision::Fixed16 => RomPrecision::Fixed16,
            Precision::Fixed8 => RomPrecision::Fixed8,
            _ => RomPrecision::Other,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;
    use std::vec;
    use std::vec::Vec;

    /// One value of every `Error` variant that exists today.
    fn every_error() -> Vec<Error> {
        vec![
            Error::Truncated { len: 3, min: 9 },
            Error::BadMagic,
            Error::UnsupportedVersion {
                found: 2,
                supported: 1,
            },
            Error::CrcMismatch {
                stored: 1,
                computed: 2,
            },
            Error::Decode("bad varint"),
            Error::Misaligned { field: "w_hh" },
            Error::TrailingBytes(3),
            Error::InvalidDimension {
                field: "hidden",
                value: 0,
            },
            Error::DimensionMismatch {
                field: "hidden",
                expected: 45,
                found: 8,
            },
            Error::BadLength {
                field: "z_init",
                expected: 16,
                found: 12,
            },
            Error::NonFinite {
                field: "b",
                index: 0,
            },
            Error::NonPositiveScale {
                field: "dt_s",
                index: 0,
            },
            Error::OutOfRange {
                field: "z_init",
                index: 0,
            },
            Error::UnsupportedActivation { layer: "dec1" },
            Error::BadDofNames {
                reason: "empty name",
            },
            Error::Encode("buffer full"),
            Error::PrecisionNeedsVersion {
                version: 1,
                needs: 2,
            },
            Error::AccumulatorOverflow {
                field: "gates",
                row: 0,
            },
        ]
    }

    #[test]
    fn every_error_variant_has_its_own_file_status() {
        let errors = every_error();
        let codes: HashSet<i32> = errors
            .iter()
            .map(|e| RomStatus::from_error(e) as i32)
            .collect();
        assert_eq!(codes.len(), errors.len(), "two variants share a code");
        for e in &errors {
            let s = RomStatus::from_error(e);
            assert!((20..40).contains(&(s as i32)), "{e:?} -> {s:?}");
            assert_ne!(s, RomStatus::FileOther, "{e:?} falls into the catch-all");
        }
        assert_eq!(
            RomStatus::from_error(&Error::Misaligned { field: "file" }),
            RomStatus::FileMisaligned
        );
    }

    #[test]
    fn codes_are_distinct_and_each_has_its_own_text() {
        let codes: HashSet<i32> = RomStatus::ALL.iter().map(|s| *s as i32).collect();
        assert_eq!(codes.len(), RomStatus::ALL.len());
        let texts: HashSet<&CStr> = RomStatus::ALL.iter().map(|s| s.text()).collect();
        assert_eq!(texts.len(), RomStatus::ALL.len());
        assert!(!texts.contains(UNKNOWN));
        for s in RomStatus::ALL {
            assert_eq!(RomStatus::from_code(s as i32), Some(s));
            assert_eq!(text_of_code(s as i32), s.text().as_ptr());
        }
        // The codes are 0..=12 and 20..=39 without gaps, so ALL cannot miss a variant.
        let expected: HashSet<i32> = (0..=12).chain(20..=39).collect();
        assert_eq!(codes, expected);
        for code in [-1, 13, 19, 40, 255, i32::MIN, i32::MAX] {
            assert_eq!(RomStatus::from_code(code), None, "{code}");
            assert_eq!(text_of_code(code), UNKNOWN.as_ptr());
        }
    }

    #[test]
    fn precisions_map_to_their_c_values() {
        assert_eq!(
            RomPrecision::from_precision(Precision::F32),
            RomPrecision::F32
        );
        assert_eq!(
            RomPrecision::from_precision(Precision::Int8),
            RomPrecision::Int8
        );
    }
}
