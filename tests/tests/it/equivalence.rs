//! The embedded engine (rom-infer, f32 and int8 files) computes what
//! the host model (rom-train, f64) computes, on random models and forcing.
//!
//! Reference in every comparison: rom-train's `Rom::predict` / `Rom::predict_latent` on a host
//! model holding exactly the weights of the file (f32 values widened to f64; for int8 the
//! dequantised `scale · q`), so the differences are arithmetic only. The tolerance is
//! `check::EQUIV_REL` (1e-4 of each channel's range over the run); the decoder additionally
//! meets the rigorous a-priori bound `check::decoder_bound` at every step and DOF.

use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use rom_infer::{decode, encode, Dims, Precision};
use rom_train::tensor::Tensor;
use ssi_rom_tests::check::{
    self, decoder_bound, deviation, latent_floor, output_floor, Scenario, EQUIV_REL,
};
use ssi_rom_tests::host::{rom_from_spec, run_engine_play, run_host};

/// Runs scenario `sc` on a `Model` of the given sizes from a file of `precision`, and on the
/// host model of the file's weights; checks outputs and latents against [`EQUIV_REL`] and the
/// decoder against its rigorous bound.
fn engine_matches_host<
    const F: usize,
    const L: usize,
    const H: usize,
    const D: usize,
    const O: usize,
>(
    sc: &Scenario,
    precision: Precision,
) -> Result<(), TestCaseError> {
    engine_matches_host_play::<F, L, H, D, O, 0>(sc, precision, false)
}

/// Relative margin around the envelope's limit (and the bounds) within which the engine's flag
/// may differ from the host's `Envelope::contains`. The engine's scaled forcing is the host's
/// rounded to f32 twice (subtraction, division): |Δs| ≤ 2⁻²³·|s|; the quadratic form then
/// moves by about 2·2⁻²³ of Σ|Σ⁻¹_ij d_i d_j| plus F² f32 roundings of its terms, below 1e-6 of
/// the distance for the well-conditioned random envelopes here; 1e-5 leaves a factor 10.
const ENVELOPE_MARGIN: f64 = 1e-5;

/// [`engine_matches_host`] for a model with `P` play operators per channel and, if `envelope`,
/// a training envelope: additionally the engine's per-step flag equals the host's
/// `Envelope::contains` except within [`ENVELOPE_MARGIN`] of the boundary.
fn engine_matches_host_play<
    const F: usize,
    const L: usize,
    const H: usize,
    const D: usize,
    const O: usize,
    const P: usize,
>(
    sc: &Scenario,
    precision: Precision,
    envelope: bool,
) -> Result<(), TestCaseError> {
    let spec = sc.spec_play(dims::<F, L, H, D, O>(), P, envelope);
    engine_matches_host_spec::<F, L, H, D, O, P>(sc, &spec, precision)
}

/// [`engine_matches_host_play`] with a random play mix: each of the `F · P` operators on its
/// own combination of the scaled forcing (format version 5).
fn engine_matches_host_mixed<
    const F: usize,
    const L: usize,
    const H: usize,
    const D: usize,
    const O: usize,
    const P: usize,
>(
    sc: &Scenario,
    precision: Precision,
    envelope: bool,
) -> Result<(), TestCaseError> {
    let spec = sc.spec_mixed(dims::<F, L, H, D, O>(), P, envelope);
    prop_assert!(spec.has_play_mix());
    engine_matches_host_spec::<F, L, H, D, O, P>(sc, &spec, precision)
}

fn dims<const F: usize, const L: usize, const H: usize, const D: usize, const O: usize>() -> Dims {
    Dims {
        forcing: F as u32,
        latent: L as u32,
        hidden: H as u32,
        dec_hidden: D as u32,
        output: O as u32,
    }
}

/// The comparison of [`engine_matches_host_play`] for the model `spec` of scenario `sc`.
fn engine_matches_host_spec<
    const F: usize,
    const L: usize,
    const H: usize,
    const D: usize,
    const O: usize,
    const P: usize,
>(
    sc: &Scenario,
    spec: &rom_infer::ModelSpec,
    precision: Precision,
) -> Result<(), TestCaseError> {
    let envelope = spec.envelope.is_some();
    let file = encode(spec, precision).map_err(|e| TestCaseError::fail(e.to_string()))?;
    // The host model gets the weights the file computes with: the spec itself for f32, the
    // dequantised weights for int8 (decode's documented result, `spec.quantised()`).
    let (weights, p) = decode(&file).map_err(|e| TestCaseError::fail(e.to_string()))?;
    prop_assert_eq!(p, precision);
    let expected = match precision {
        Precision::Int8 => spec.quantised(),
        _ => spec.clone(),
    };
    prop_assert!(
        weights == expected,
        "decode(encode(spec)) is not the spec's weights"
    );
    let forcing = sc.forcing(spec);
    let engine = run_engine_play::<F, L, H, D, O, P>(&file, &forcing)
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    let rom = rom_from_spec(&weights, sc.model_seed);
    let host = run_host(&rom, &forcing);
    prop_assert_eq!(engine.steps(), sc.steps);
    prop_assert_eq!(host.steps(), sc.steps);
    prop_assert_eq!(engine.outside.is_some(), envelope);
    if let (Some(e), Some(h), Some(env)) = (&engine.outside, &host.outside, &rom.envelope) {
        for (k, (fe, fh)) in e.iter().zip(h).enumerate() {
            if fe != fh {
                let s: Vec<f64> = (0..F)
                    .map(|c| {
                        (f64::from(forcing[k * F + c]) - rom.load_scaling.offset[c])
                            / rom.load_scaling.scale[c]
                    })
                    .collect();
                let near_limit =
                    (env.distance(&s) - env.limit).abs() <= ENVELOPE_MARGIN * env.limit.max(1.0);
                let near_bound = s
                    .iter()
                    .zip(env.min.iter().zip(&env.max))
                    .any(|(v, (a, b))| {
                        (v - a).abs().min((v - b).abs()) <= ENVELOPE_MARGIN * a.abs().max(b.abs())
                    });
                prop_assert!(
                    near_limit || near_bound,
                    "step {k}: engine outside = {fe}, host outside = {fh}, distance {} limit {}",
                    env.distance(&s),
                    env.limit
                );
            }
        }
    }

    let dz = deviation(&engine.z, &host.z, L, &latent_floor(&weights));
    prop_assert!(
        dz.rel <= EQUIV_REL,
        "latent {} at step {}: |Δz| = {:.3e}, {:.3e} of its range (tolerance {EQUIV_REL:e})",
        dz.channel,
        dz.step,
        dz.abs,
        dz.rel
    );
    let dx = deviation(&engine.x, &host.x, O, &output_floor(&weights));
    prop_assert!(
        dx.rel <= EQUIV_REL,
        "DOF {} at step {}: |Δx| = {:.3e} m, {:.3e} of its range (tolerance {EQUIV_REL:e})",
        dx.channel,
        dx.step,
        dx.abs,
        dx.rel
    );

    // The decoder alone, on the engine's own latents: the host's decode of the same z against
    // the engine's x, within the rigorous bound (no recursion, so no contraction assumption).
    let z_engine = Tensor::from_fn(L, sc.steps, |l, k| engine.z[k * L + l]);
    let x_host = rom.decode(&z_engine);
    for k in 0..sc.steps {
        let z: Vec<f32> = engine.z[k * L..(k + 1) * L]
            .iter()
            .map(|&v| v as f32)
            .collect();
        let bound = decoder_bound(&weights, &z);
        for (i, b) in bound.iter().enumerate() {
            let err = (engine.x[k * O + i] - x_host.get(i, k)).abs();
            prop_assert!(
                err <= *b,
                "decoder DOF {i} at step {k}: |Δx| = {err:.3e} m > bound {b:.3e} m"
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(check::config(48))]

    /// The study's architecture, f32 file, up to 300 steps.
    #[test]
    fn f32_engine_matches_host_study(sc in check::scenario(300)) {
        engine_matches_host::<4, 4, 45, 62, 62>(&sc, Precision::F32)?;
    }

    /// The study's architecture, int8 file vs the host model of the dequantised weights.
    #[test]
    fn int8_engine_matches_dequantised_host_study(sc in check::scenario(300)) {
        engine_matches_host::<4, 4, 45, 62, 62>(&sc, Precision::Int8)?;
    }
}

proptest! {
    #![proptest_config(check::config(24))]

    #[test]
    fn f32_engine_with_eight_play_operators_and_envelope_matches_host_study(
        sc in check::scenario(300),
    ) {
        engine_matches_host_play::<4, 4, 45, 62, 62, 8>(&sc, Precision::F32, true)?;
    }

    #[test]
    fn f32_engine_with_four_play_operators_matches_host_study(sc in check::scenario(300)) {
        engine_matches_host_play::<4, 4, 45, 62, 62, 4>(&sc, Precision::F32, false)?;
    }

    #[test]
    fn int8_engine_with_eight_play_operators_and_envelope_matches_dequantised_host_study(
        sc in check::scenario(300),
    ) {
        engine_matches_host_play::<4, 4, 45, 62, 62, 8>(&sc, Precision::Int8, true)?;
    }
}

proptest! {
    #![proptest_config(check::config(24))]

    /// Play mix (format version 5): 32 operators, each on its own combination of the four
    /// scaled loads, with an envelope.
    #[test]
    fn f32_engine_with_32_mixed_play_operators_and_envelope_matches_host_study(
        sc in check::scenario(300),
    ) {
        engine_matches_host_mixed::<4, 4, 45, 62, 62, 8>(&sc, Precision::F32, true)?;
    }

    #[test]
    fn int8_engine_with_32_mixed_play_operators_matches_dequantised_host_study(
        sc in check::scenario(300),
    ) {
        engine_matches_host_mixed::<4, 4, 45, 62, 62, 8>(&sc, Precision::Int8, false)?;
    }
}

proptest! {
    #![proptest_config(check::config(8))]

    /// 96 mixed operators (P = 24, the size of 12 bending-plane directions × 8 thresholds).
    #[test]
    fn f32_engine_with_96_mixed_play_operators_matches_host_study(sc in check::scenario(200)) {
        engine_matches_host_mixed::<4, 4, 45, 62, 62, 24>(&sc, Precision::F32, false)?;
    }
}

proptest! {
    #![proptest_config(check::config(128))]

    #[test]
    fn engines_with_mixed_play_match_host_odd_and_all_ones(
        sc in check::scenario(300),
        int8 in any::<bool>(),
    ) {
        let p = if int8 { Precision::Int8 } else { Precision::F32 };
        engine_matches_host_mixed::<3, 5, 7, 9, 11, 3>(&sc, p, true)?;
        engine_matches_host_mixed::<1, 1, 1, 1, 1, 2>(&sc, p, false)?;
    }

    #[test]
    fn f32_engine_with_play_and_envelope_matches_host_odd(sc in check::scenario(300)) {
        engine_matches_host_play::<3, 5, 7, 9, 11, 3>(&sc, Precision::F32, true)?;
    }

    #[test]
    fn int8_engine_with_play_matches_dequantised_host_all_ones(sc in check::scenario(300)) {
        engine_matches_host_play::<1, 1, 1, 1, 1, 2>(&sc, Precision::Int8, true)?;
    }

    /// Every size 1: the smallest model the const-generic API admits.
    #[test]
    fn f32_engine_matches_host_all_ones(sc in check::scenario(300)) {
        engine_matches_host::<1, 1, 1, 1, 1>(&sc, Precision::F32)?;
    }

    /// Odd sizes, none of them a multiple of the kernels' four lanes, 3 forcing channels.
    #[test]
    fn f32_engine_matches_host_odd(sc in check::scenario(300)) {
        engine_matches_host::<3, 5, 7, 9, 11>(&sc, Precision::F32)?;
    }

    /// A small four-channel model (the forcing rom-train trains on).
    #[test]
    fn f32_engine_matches_host_small(sc in check::scenario(300)) {
        engine_matches_host::<4, 2, 8, 16, 12>(&sc, Precision::F32)?;
    }

    /// int8, odd sizes.
    #[test]
    fn int8_engine_matches_dequantised_host_odd(sc in check::scenario(300)) {
        engine_matches_host::<3, 5, 7, 9, 11>(&sc, Precision::Int8)?;
    }

    /// int8, every size 1.
    #[test]
    fn int8_engine_matches_dequantised_host_all_ones(sc in check::scenario(300)) {
        engine_matches_host::<1, 1, 1, 1, 1>(&sc, Precision::Int8)?;
    }
}
