//! The model file as rom-train exports it and rom-infer loads it.
//!
//! References: the host model's own weights (export must write them bit for bit), the file's
//! own bytes (re-encoding a decoded file must reproduce it), and for corrupted files the
//! loader's documented order of checks (rom-infer/FORMAT.md, "What a loader checks").

use proptest::prelude::*;
use rom_infer::{crc32, decode, encode, Dims, Error, Model, ModelSpec, Precision, StudyModel};
use ssi_rom_tests::check;
use ssi_rom_tests::host::{rom_from_spec, AlignedBytes};

/// A small four-channel architecture whose files are short enough to corrupt exhaustively.
const SMALL: Dims = Dims {
    forcing: 4,
    latent: 2,
    hidden: 3,
    dec_hidden: 5,
    output: 6,
};
type SmallModel<'a> = Model<'a, 4, 2, 3, 5, 6>;

/// Every number of a spec as bits, in file order, with the names: equality of this is bitwise
/// equality (`ModelSpec`'s `==` compares f32 values, so −0 == +0 there).
fn bits(spec: &ModelSpec) -> (Dims, u32, Vec<String>, Vec<u32>) {
    let arrays = [
        &spec.forcing_offset,
        &spec.forcing_scale,
        &spec.latent_offset,
        &spec.latent_scale,
        &spec.output_offset,
        &spec.output_scale,
        &spec.z_init,
        &spec.w_ih,
        &spec.w_hh,
        &spec.b,
        &spec.w_head,
        &spec.b_head,
        &spec.w_dec1,
        &spec.b_dec1,
        &spec.w_dec2,
        &spec.b_dec2,
    ];
    let mut all = Vec::new();
    for a in arrays {
        all.push(a.len() as u32);
        all.extend(a.iter().map(|v| v.to_bits()));
    }
    (spec.dims, spec.dt_s.to_bits(), spec.dof_names.clone(), all)
}

/// Checks export of the host model of `spec` at both precisions: `export::spec` gives back the
/// spec bit for bit, the f32 file decodes to it bit for bit and re-encodes to the same bytes,
/// the int8 file decodes to `spec.quantised()`, and both load with the file's metadata.
fn export_round_trip<
    const F: usize,
    const L: usize,
    const H: usize,
    const D: usize,
    const O: usize,
>(
    spec: &ModelSpec,
) -> Result<(), TestCaseError> {
    let rom = rom_from_spec(spec, 1);
    prop_assert!(
        bits(&rom_train::export::spec(&rom)) == bits(spec),
        "export::spec"
    );
    for precision in [Precision::F32, Precision::Int8] {
        let file = rom_train::export::encode(&rom, precision)
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        let (back, p) = decode(&file).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(p, precision);
        let expected = match precision {
            Precision::Int8 => spec.quantised(),
            _ => spec.clone(),
        };
        prop_assert!(
            bits(&back) == bits(&expected),
            "decode of the {precision:?} file"
        );
        if precision == Precision::F32 {
            let again =
                encode(&back, Precision::F32).map_err(|e| TestCaseError::fail(e.to_string()))?;
            prop_assert!(
                again == file,
                "re-encoding a decoded f32 file changes its bytes"
            );
        }
        let aligned = AlignedBytes::new(&file);
        let model = Model::<F, L, H, D, O>::from_bytes(aligned.bytes())
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(model.precision(), precision);
        prop_assert_eq!(model.dims(), spec.dims);
        prop_assert_eq!(model.dt_s().to_bits(), spec.dt_s.to_bits());
        prop_assert!(model
            .dof_names()
            .eq(spec.dof_names.iter().map(String::as_str)));
    }
    Ok(())
}

proptest! {
    #![proptest_config(check::config(32))]

    /// Export of the study architecture is lossless (f32) and exact to the documented
    /// quantisation (int8).
    #[test]
    fn export_round_trips_study(seed in any::<u64>()) {
        export_round_trip::<4, 4, 45, 62, 62>(&ModelSpec::random(seed, Dims::STUDY))?;
    }

    /// The same for a small architecture.
    #[test]
    fn export_round_trips_small(seed in any::<u64>()) {
        export_round_trip::<4, 2, 3, 5, 6>(&ModelSpec::random(seed, SMALL))?;
    }
}

/// `from_bytes` of `bytes` (copied to an aligned address) as a model of the small sizes.
fn load_small(bytes: &[u8]) -> Result<(), Error> {
    SmallModel::from_bytes(AlignedBytes::new(bytes).bytes()).map(|_| ())
}

/// The same for the study sizes.
fn load_study(bytes: &[u8]) -> Result<(), Error> {
    StudyModel::from_bytes(AlignedBytes::new(bytes).bytes()).map(|_| ())
}

/// Flips bit `bit` of byte `at` and checks the loader rejects the file: bytes 0–3 (magic) with
/// `BadMagic`, byte 4 (the version varint) with any error, every later byte with
/// `CrcMismatch` (CRC-32 detects every single-bit error, and the CRC is checked right after
/// the version).
fn assert_flip_rejected(file: &[u8], at: usize, bit: u32, load: fn(&[u8]) -> Result<(), Error>) {
    let mut bad = AlignedBytes::new(file);
    bad.bytes_mut()[at] ^= 1 << bit;
    let err = load(bad.bytes()).expect_err(&format!("flip of bit {bit} of byte {at} loaded"));
    match at {
        0..=3 => assert_eq!(err, Error::BadMagic, "byte {at} bit {bit}"),
        4 => {}
        _ => assert!(
            matches!(err, Error::CrcMismatch { .. }),
            "byte {at} bit {bit}: {err:?}"
        ),
    }
}

#[test]
fn every_bit_flip_and_truncation_of_a_small_file_is_rejected() {
    // Exhaustive: every bit of every byte, and every proper prefix, of both precisions.
    for precision in [Precision::F32, Precision::Int8] {
        let file = encode(&ModelSpec::random(11, SMALL), precision).unwrap();
        load_small(&file).unwrap();
        for at in 0..file.len() {
            for bit in 0..8 {
                assert_flip_rejected(&file, at, bit, load_small);
            }
        }
        for len in 0..file.len() {
            assert!(
                load_small(&file[..len]).is_err(),
                "{precision:?} prefix of {len} bytes loaded"
            );
        }
    }
}

#[test]
fn sampled_bit_flips_and_truncations_of_a_study_file_are_rejected() {
    // Sampled, deterministically: exhaustive over a 57 KB file is 459 k loads each computing a
    // CRC over the whole file (minutes). Every bit of the first 512 bytes (header, names, all
    // normalisation vectors and the start of w_ih) and of the last 16 (end of dec2.b, CRC),
    // and every bit of every 97th byte in between (97 is prime, so the sampled bytes fall on
    // every position within the 4-byte floats). Prefixes: every length below 512, every 61st,
    // and the last 64.
    for precision in [Precision::F32, Precision::Int8] {
        let file = encode(&ModelSpec::random(12, Dims::STUDY), precision).unwrap();
        load_study(&file).unwrap();
        let n = file.len();
        let flips = (0..512).chain((512..n - 16).step_by(97)).chain(n - 16..n);
        for at in flips {
            for bit in 0..8 {
                assert_flip_rejected(&file, at, bit, load_study);
            }
        }
        let cuts = (0..512).chain((512..n).step_by(61)).chain(n - 64..n);
        for len in cuts {
            assert!(
                load_study(&file[..len]).is_err(),
                "{precision:?} prefix of {len} bytes loaded"
            );
        }
    }
}

/// Hostile inputs: arbitrary bytes, arbitrary bodies behind a valid header and CRC, and valid
/// files with arbitrary edits behind a recomputed CRC (the last two get past the CRC and
/// exercise the decoder and the content checks).
fn hostile() -> impl Strategy<Value = Vec<u8>> {
    let valid = encode(&ModelSpec::random(13, SMALL), Precision::Int8).unwrap();
    let with_crc = |mut body: Vec<u8>| {
        let crc = crc32(&body);
        body.extend_from_slice(&crc.to_le_bytes());
        body
    };
    prop_oneof![
        proptest::collection::vec(any::<u8>(), 0..1024),
        proptest::collection::vec(any::<u8>(), 0..1024).prop_map(move |tail| {
            let mut body = b"SSIR\x01".to_vec();
            body.extend(tail);
            with_crc(body)
        }),
        proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8).prop_map(
            move |edits| {
                let mut body = valid[..valid.len() - 4].to_vec();
                for (at, byte) in edits {
                    let i = at.index(body.len());
                    body[i] = byte;
                }
                with_crc(body)
            }
        ),
    ]
}

proptest! {
    #![proptest_config(check::config(4096))]

    /// No byte string panics the loader; `from_bytes` (in place) and `decode` (the host
    /// reader) accept and reject the same strings; an accepted one steps without panicking and
    /// keeps its latent in [−1, 1] (or NaN, for a model whose finite weights overflow).
    #[test]
    fn hostile_bytes_never_panic(bytes in hostile()) {
        let aligned = AlignedBytes::new(&bytes);
        let small = SmallModel::from_bytes(aligned.bytes());
        let study = StudyModel::from_bytes(aligned.bytes());
        let host = decode(&bytes);
        match &host {
            Ok((spec, _)) => {
                prop_assert_eq!(small.is_ok(), spec.dims == SMALL);
                prop_assert_eq!(study.is_ok(), spec.dims == Dims::STUDY);
            }
            Err(_) => prop_assert!(small.is_err() && study.is_err()),
        }
        if let Ok(model) = small {
            let mut state = model.new_state();
            for k in 0..8 {
                let u = [1.0e6 * k as f32, -2.0e6, 3.0e7, -4.0e7];
                model.step(&mut state, &u);
                prop_assert!(state.latent().iter().all(|z| z.is_nan() || (-1.0..=1.0).contains(z)));
            }
        }
        // A random string passes magic, version and CRC with probability 2⁻⁶⁸: treat it as
        // impossible, so raw random bytes must be rejected.
        if !bytes.starts_with(b"SSIR") {
            prop_assert!(host.is_err());
        }
    }
}

#[test]
fn a_misaligned_file_is_reported_not_read() {
    // FORMAT.md: the loader reads arrays in place and reports `Misaligned` for a byte string at
    // an address not divisible by 4 (checked after the CRC).
    let file = encode(&ModelSpec::random(14, SMALL), Precision::F32).unwrap();
    let buf = AlignedBytes::new(&[&[0u8][..], &file].concat());
    let shifted = &buf.bytes()[1..];
    assert_eq!(
        SmallModel::from_bytes(shifted).unwrap_err(),
        Error::Misaligned { field: "file" }
    );
}
