//! The latent skip (format v4) in rom-infer's f32 and int8 engines against `reference`, a
//! plain f64 implementation of docs/rom-math.md with play operators and the skip, on random
//! models with the skip layouts rom-train fits (35, 67 and 195 terms for the study sizes) and
//! random forcing; the tolerance is the equivalence tests' `check::EQUIV_REL` (1e-4 of each
//! channel's range). The reference itself is checked against rom-train's `Rom::predict` on
//! the same models without the skip, so it computes what the host model computes.

use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use rom_infer::{decode, encode, Dims, ModelSpec, Precision};
use ssi_rom_tests::check::{self, deviation, latent_floor, output_floor, Scenario, EQUIV_REL};
use ssi_rom_tests::host::{rom_from_spec, run_engine_play, run_host, Run};
use ssi_rom_tests::reference::run_reference;

fn dims<const F: usize, const L: usize, const H: usize, const D: usize, const O: usize>() -> Dims {
    Dims {
        forcing: F as u32,
        latent: L as u32,
        hidden: H as u32,
        dec_hidden: D as u32,
        output: O as u32,
    }
}

/// Outputs and latents of `a` within [`EQUIV_REL`] of `b`'s ranges.
fn agree(a: &Run, b: &Run, spec: &ModelSpec, what: &str) -> Result<(), TestCaseError> {
    let dz = deviation(&a.z, &b.z, a.latent, &latent_floor(spec));
    prop_assert!(
        dz.rel <= EQUIV_REL,
        "{what}: latent {} at step {}: |Δz| = {:.3e}, {:.3e} of its range",
        dz.channel,
        dz.step,
        dz.abs,
        dz.rel
    );
    let dx = deviation(&a.x, &b.x, a.outputs, &output_floor(spec));
    prop_assert!(
        dx.rel <= EQUIV_REL,
        "{what}: DOF {} at step {}: |Δx| = {:.3e} m, {:.3e} of its range",
        dx.channel,
        dx.step,
        dx.abs,
        dx.rel
    );
    Ok(())
}

/// Scenario `sc` with `P` play operators (`mixed`: with a random play mix) and a random skip
/// (`products`: play × forcing terms too) as a file of `precision`: the engine against the
/// reference on the file's weights.
fn engine_with_skip_matches_reference<
    const F: usize,
    const L: usize,
    const H: usize,
    const D: usize,
    const O: usize,
    const P: usize,
>(
    sc: &Scenario,
    precision: Precision,
    products: bool,
    mixed: bool,
) -> Result<(), TestCaseError> {
    let spec = if mixed {
        sc.spec_mixed(dims::<F, L, H, D, O>(), P, false)
    } else {
        sc.spec_play(dims::<F, L, H, D, O>(), P, false)
    }
    .with_random_skip(sc.model_seed ^ 0x5c1f, products);
    let file = encode(&spec, precision).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let (weights, _) = decode(&file).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let expected = match precision {
        Precision::Int8 => spec.quantised(),
        _ => spec.clone(),
    };
    prop_assert!(
        weights == expected,
        "decode(encode(spec)) is not the spec's weights"
    );
    let forcing = sc.forcing(&spec);
    let engine = run_engine_play::<F, L, H, D, O, P>(&file, &forcing)
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    let reference = run_reference(&weights, &forcing);
    agree(&engine, &reference, &weights, "engine vs reference")?;
    // The skip matters: the same weights without it give a different latent.
    let plain = ModelSpec {
        skip: None,
        ..weights.clone()
    };
    let without = run_reference(&plain, &forcing);
    let moved = engine
        .z
        .iter()
        .zip(&without.z)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    prop_assert!(moved > 1e-3, "the skip moves the latent by only {moved:e}");
    Ok(())
}

proptest! {
    #![proptest_config(check::config(24))]

    /// The reference is the host model: with and without play and latent skip, it agrees with
    /// `Rom::predict` far inside the tolerance (both f64; only the summation order differs).
    #[test]
    fn the_reference_computes_what_the_host_model_computes(
        sc in check::scenario(200),
        play in 0usize..=8,
        skip in any::<bool>(),
        products in any::<bool>(),
        mixed in any::<bool>(),
    ) {
        let mut spec = if mixed {
            sc.spec_mixed(Dims::STUDY, play, false)
        } else {
            sc.spec_play(Dims::STUDY, play, false)
        };
        if skip {
            spec = spec.with_random_skip(sc.model_seed ^ 0x5c1f, products && play > 0);
        }
        let forcing = sc.forcing(&spec);
        let host = run_host(&rom_from_spec(&spec, sc.model_seed), &forcing);
        let reference = run_reference(&spec, &forcing);
        let dz = deviation(&reference.z, &host.z, 4, &latent_floor(&spec));
        let dx = deviation(&reference.x, &host.x, 62, &output_floor(&spec));
        prop_assert!(dz.rel < 1e-9 && dx.rel < 1e-9, "{dz:?} {dx:?}");
    }

    /// Study sizes, 35 terms (cubic in the four scaled loads), no play.
    #[test]
    fn f32_engine_with_a_cubic_skip_matches_the_reference_study(sc in check::scenario(300)) {
        engine_with_skip_matches_reference::<4, 4, 45, 62, 62, 0>(&sc, Precision::F32, false, false)?;
    }

    /// Study sizes with 8 play operators: 67 terms, or 195 with play × load products.
    #[test]
    fn f32_engine_with_play_and_a_skip_matches_the_reference_study(
        sc in check::scenario(300),
        products in any::<bool>(),
        mixed in any::<bool>(),
    ) {
        engine_with_skip_matches_reference::<4, 4, 45, 62, 62, 8>(&sc, Precision::F32, products, mixed)?;
    }

    /// int8 against the reference on the dequantised weights (skip weights included).
    #[test]
    fn int8_engine_with_play_and_a_skip_matches_the_dequantised_reference_study(
        sc in check::scenario(300),
        products in any::<bool>(),
        mixed in any::<bool>(),
    ) {
        engine_with_skip_matches_reference::<4, 4, 45, 62, 62, 8>(&sc, Precision::Int8, products, mixed)?;
    }
}

proptest! {
    #![proptest_config(check::config(64))]

    /// Odd sizes (3 channels, 2 play operators: 20 + 6 + 18 terms) and every size 1.
    #[test]
    fn engines_with_a_skip_match_the_reference_odd_and_all_ones(
        sc in check::scenario(200),
        products in any::<bool>(),
        int8 in any::<bool>(),
        mixed in any::<bool>(),
    ) {
        let p = if int8 { Precision::Int8 } else { Precision::F32 };
        engine_with_skip_matches_reference::<3, 5, 7, 9, 11, 2>(&sc, p, products, mixed)?;
        engine_with_skip_matches_reference::<1, 1, 1, 1, 1, 1>(&sc, p, products, mixed)?;
    }
}
