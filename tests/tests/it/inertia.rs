//! The inertia correction (format v6, docs/rom-math.md "Inertia correction"): the f64
//! reference, which adds `w · (s_k − 2 s_{k−1} + s_{k−2})` to each output, computes what
//! rom-train's `Rom::predict` computes (whose `Inertia` acts on the physical load
//! acceleration: a second implementation of the same step), and rom-infer's f32 and int8
//! engines, with play operators, a mix and the latent skip, agree with it to `EQUIV_REL`.

use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use rom_infer::{decode, encode, Dims, ModelSpec, Precision};
use ssi_rom_tests::check::{self, deviation, latent_floor, output_floor, Scenario, EQUIV_REL};
use ssi_rom_tests::host::{rom_from_spec, run_engine_play, run_host};
use ssi_rom_tests::reference::run_reference;

/// The scenario's study-sized model with `P` play operators (mixed or not), a skip when
/// `skip`, and a random inertia correction.
fn spec<const P: usize>(sc: &Scenario, mixed: bool, skip: bool) -> ModelSpec {
    let mut spec = if mixed {
        sc.spec_mixed(Dims::STUDY, P, false)
    } else {
        sc.spec_play(Dims::STUDY, P, false)
    };
    if skip {
        spec = spec.with_random_skip(sc.model_seed ^ 0x5c1f, false);
    }
    spec.with_random_inertia(sc.model_seed ^ 0x1e27)
}

/// The engine on `spec` as a file of `precision` against the reference on the file's weights;
/// and the correction matters: the same weights without it give outputs farther apart than
/// the tolerance.
fn engine_matches_reference<const P: usize>(
    sc: &Scenario,
    precision: Precision,
    mixed: bool,
    skip: bool,
) -> Result<(), TestCaseError> {
    let spec = spec::<P>(sc, mixed, skip);
    let file = encode(&spec, precision).map_err(|e| TestCaseError::fail(e.to_string()))?;
    prop_assert_eq!(file[4], 6, "a file with the correction is format v6");
    let (weights, _) = decode(&file).map_err(|e| TestCaseError::fail(e.to_string()))?;
    prop_assert!(
        weights.inertia == spec.inertia,
        "the weights are stored as f32"
    );
    let forcing = sc.forcing(&spec);
    let engine = run_engine_play::<4, 4, 45, 62, 62, P>(&file, &forcing)
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    let reference = run_reference(&weights, &forcing);
    let dz = deviation(&engine.z, &reference.z, 4, &latent_floor(&weights));
    let dx = deviation(&engine.x, &reference.x, 62, &output_floor(&weights));
    prop_assert!(dz.rel <= EQUIV_REL, "latent: {dz:?}");
    prop_assert!(dx.rel <= EQUIV_REL, "output: {dx:?}");
    let without = run_reference(
        &ModelSpec {
            inertia: None,
            ..weights.clone()
        },
        &forcing,
    );
    let moved = deviation(&without.x, &reference.x, 62, &output_floor(&weights));
    prop_assert!(
        moved.rel > 100.0 * EQUIV_REL,
        "the correction moves the output by {moved:?}"
    );
    // It changes the outputs only: the latent is the same to rounding.
    let dz0 = deviation(&without.z, &reference.z, 4, &latent_floor(&weights));
    prop_assert!(dz0.abs == 0.0, "{dz0:?}");
    Ok(())
}

proptest! {
    #![proptest_config(check::config(24))]

    /// The reference is the host model with the correction, with and without play operators
    /// and skip: both f64, so far inside the tolerance.
    #[test]
    fn the_reference_computes_what_the_host_model_computes(
        sc in check::scenario(200),
        play in any::<bool>(),
        mixed in any::<bool>(),
        skip in any::<bool>(),
    ) {
        let spec = if play { spec::<8>(&sc, mixed, skip) } else { spec::<0>(&sc, false, skip) };
        let forcing = sc.forcing(&spec);
        let rom = rom_from_spec(&spec, sc.model_seed);
        prop_assert!(rom.inertia.is_some());
        let host = run_host(&rom, &forcing);
        let reference = run_reference(&spec, &forcing);
        let dz = deviation(&reference.z, &host.z, 4, &latent_floor(&spec));
        let dx = deviation(&reference.x, &host.x, 62, &output_floor(&spec));
        prop_assert!(dz.rel < 1e-9 && dx.rel < 1e-9, "{dz:?} {dx:?}");
    }

    /// f32 engine, study sizes, no play.
    #[test]
    fn f32_engine_with_the_correction_matches_the_reference(
        sc in check::scenario(300),
        skip in any::<bool>(),
    ) {
        engine_matches_reference::<0>(&sc, Precision::F32, false, skip)?;
    }

    /// f32 and int8 engines with 8 play operators, mixed or not, and the skip.
    #[test]
    fn play_engines_with_the_correction_match_the_reference(
        sc in check::scenario(300),
        int8 in any::<bool>(),
        mixed in any::<bool>(),
    ) {
        let precision = if int8 { Precision::Int8 } else { Precision::F32 };
        engine_matches_reference::<8>(&sc, precision, mixed, true)?;
    }
}
