//! The fixed-point engine (rom-infer, Fixed16 and Fixed8 files).
//!
//! - Bit for bit against `fixed_ref`, a second implementation of FORMAT.md's integer
//!   arithmetic (i64 sums checked against the i32 range): random models and forcing, and
//!   adversarial ones (LSTM weights up to 20× their realistic range, forcing up to 50× its
//!   range so the inputs sit at the i16 limits, narrow input ranges).
//! - Against the f32 engine on the same spec: at every step and DOF, the decoder's difference
//!   stays within a bound derived from the two latents, the row exponents and the table error
//!   (no recursion in the decoder, so the bound is rigorous); the latents themselves agree within
//!   a tolerance measured, not proven (the LSTM recursion has no a-priori bound).

use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use rom_infer::{
    decode_fixed, decode_fixed_skip, encode, encode_with_forcing_range, Dims, Precision,
};
use ssi_rom_tests::check::{self, Scenario};
use ssi_rom_tests::fixed_ref::FixedReference;
use ssi_rom_tests::host::run_engine_play;

/// An engine run of `file` against the reference over `forcing`: every output and latent bit.
fn bit_exact<
    const FORCING: usize,
    const LATENT: usize,
    const HIDDEN: usize,
    const DEC_HIDDEN: usize,
    const OUTPUT: usize,
>(
    file: &[u8],
    forcing: &[f32],
) -> Result<(), TestCaseError> {
    bit_exact_play::<FORCING, LATENT, HIDDEN, DEC_HIDDEN, OUTPUT, 0>(file, forcing)
}

/// [`bit_exact`] for a model with `PLAY` play operators per channel: the engine's integer play
/// stage against the reference's, written from FORMAT.md.
fn bit_exact_play<
    const FORCING: usize,
    const LATENT: usize,
    const HIDDEN: usize,
    const DEC_HIDDEN: usize,
    const OUTPUT: usize,
    const PLAY: usize,
>(
    file: &[u8],
    forcing: &[f32],
) -> Result<(), TestCaseError> {
    let run = run_engine_play::<FORCING, LATENT, HIDDEN, DEC_HIDDEN, OUTPUT, PLAY>(file, forcing)
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    let spec = decode_fixed(file).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let skip = decode_fixed_skip(file).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let mut reference = FixedReference::new(&spec).with_skip(skip);
    for (k, fk) in forcing.chunks_exact(FORCING).enumerate() {
        let (x, z) = reference.step(fk);
        for (i, v) in x.iter().enumerate() {
            let got = run.x[k * OUTPUT + i];
            prop_assert_eq!(got, f64::from(*v), "step {} output {}", k, i);
        }
        for (j, v) in z.iter().enumerate() {
            prop_assert_eq!(
                run.z[k * LATENT + j],
                f64::from(*v),
                "step {} latent {}",
                k,
                j
            );
        }
    }
    prop_assert!(reference.max_acc <= i64::from(i32::MAX));
    Ok(())
}

fn file_of(sc: &Scenario, dims: Dims, p: Precision, range: f32) -> Result<Vec<u8>, TestCaseError> {
    let spec = sc.spec(dims);
    let ranges = vec![range; dims.forcing as usize];
    encode_with_forcing_range(&spec, p, &ranges).map_err(|e| TestCaseError::fail(e.to_string()))
}

const SMALL: Dims = Dims {
    forcing: 3,
    latent: 5,
    hidden: 7,
    dec_hidden: 9,
    output: 11,
};

/// Adversarial scenarios: LSTM gains to 20 (saturated gates, large folded weights), forcing to
/// 50× its range, input ranges from 0.25 (inputs saturate at ±2¹⁵) to 8.
fn adversarial() -> impl Strategy<Value = (Scenario, f32)> {
    (
        any::<u64>(),
        0.5f32..=20.0,
        any::<u64>(),
        0.1f32..=50.0,
        16usize..=120,
        0.25f32..=8.0,
    )
        .prop_map(
            |(model_seed, lstm_gain, forcing_seed, forcing_gain, steps, range)| {
                (
                    Scenario {
                        model_seed,
                        lstm_gain,
                        forcing_seed,
                        forcing_gain,
                        steps,
                    },
                    range,
                )
            },
        )
}

proptest! {
    #![proptest_config(check::config(16))]

    #[test]
    fn fixed16_study_equals_the_integer_reference(sc in check::scenario(200)) {
        let spec = sc.spec(Dims::STUDY);
        let file = encode(&spec, Precision::Fixed16).map_err(|e| TestCaseError::fail(e.to_string()))?;
        bit_exact::<4, 4, 45, 62, 62>(&file, &sc.forcing(&spec))?;
    }

    #[test]
    fn fixed8_study_equals_the_integer_reference(sc in check::scenario(200)) {
        let spec = sc.spec(Dims::STUDY);
        let file = encode(&spec, Precision::Fixed8).map_err(|e| TestCaseError::fail(e.to_string()))?;
        bit_exact::<4, 4, 45, 62, 62>(&file, &sc.forcing(&spec))?;
    }

    #[test]
    fn fixed_study_with_eight_play_operators_equals_the_integer_reference(
        sc in check::scenario(200),
        eight in any::<bool>(),
    ) {
        let p = if eight { Precision::Fixed8 } else { Precision::Fixed16 };
        let spec = sc.spec_play(Dims::STUDY, 8, true);
        let file = encode(&spec, p).map_err(|e| TestCaseError::fail(e.to_string()))?;
        bit_exact_play::<4, 4, 45, 62, 62, 8>(&file, &sc.forcing(&spec))?;
        // Adversarial: a narrow input range saturates s_q, the play outputs follow to the rails.
        let file = encode_with_forcing_range(&spec, p, &[0.5; 4])
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        bit_exact_play::<4, 4, 45, 62, 62, 8>(&file, &sc.forcing(&spec))?;
    }

    /// The latent skip in integers: 67 terms (cubic in the forcing, play outputs linearly) or
    /// 195 (with play × forcing products), the default range and a narrow one that saturates
    /// s_q, so terms of inputs at ±2¹⁵ (products reaching 2¹⁵ exactly) occur.
    #[test]
    fn fixed_study_with_play_and_a_latent_skip_equals_the_integer_reference(
        sc in check::scenario(150),
        eight in any::<bool>(),
        products in any::<bool>(),
    ) {
        let p = if eight { Precision::Fixed8 } else { Precision::Fixed16 };
        let spec = sc.spec_play(Dims::STUDY, 8, true).with_random_skip(sc.model_seed, products);
        let file = encode(&spec, p).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!(decode_fixed_skip(&file).unwrap().is_some());
        bit_exact_play::<4, 4, 45, 62, 62, 8>(&file, &sc.forcing(&spec))?;
        let file = encode_with_forcing_range(&spec, p, &[0.5; 4])
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        bit_exact_play::<4, 4, 45, 62, 62, 8>(&file, &sc.forcing(&spec))?;
        // Without play: terms of the forcing alone, odd sizes.
        let small = sc.spec(SMALL).with_random_skip(sc.forcing_seed, false);
        let file = encode_with_forcing_range(&small, p, &[3.0; 3])
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        bit_exact::<3, 5, 7, 9, 11>(&file, &sc.forcing(&small))?;
    }

    /// The play mix in integers (format v5): 32 operators on their own combinations of the
    /// four scaled loads, with an envelope and a latent skip (play outputs linearly, or with
    /// play × load products), at the default range and at a narrow one that saturates s_q and
    /// drives the mixed inputs to the i16 rails; then odd sizes (3 per channel) and all ones.
    #[test]
    fn fixed_study_with_32_mixed_play_operators_equals_the_integer_reference(
        sc in check::scenario(150),
        eight in any::<bool>(),
        products in any::<bool>(),
    ) {
        let p = if eight { Precision::Fixed8 } else { Precision::Fixed16 };
        let spec = sc.spec_mixed(Dims::STUDY, 8, true).with_random_skip(sc.model_seed, products);
        let file = encode(&spec, p).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(file[4], 5);
        prop_assert_eq!(decode_fixed(&file).unwrap().play_mix.len(), 4 * 8 * 4);
        bit_exact_play::<4, 4, 45, 62, 62, 8>(&file, &sc.forcing(&spec))?;
        let file = encode_with_forcing_range(&spec, p, &[0.5; 4])
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        bit_exact_play::<4, 4, 45, 62, 62, 8>(&file, &sc.forcing(&spec))?;
        let small = sc.spec_mixed(SMALL, 3, false);
        let file = encode_with_forcing_range(&small, p, &[3.0, 1.0, 0.25])
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        bit_exact_play::<3, 5, 7, 9, 11, 3>(&file, &sc.forcing(&small))?;
        let one = Dims { forcing: 1, latent: 1, hidden: 1, dec_hidden: 1, output: 1 };
        let ones = sc.spec_mixed(one, 2, false);
        let file = encode(&ones, p).map_err(|e| TestCaseError::fail(e.to_string()))?;
        bit_exact_play::<1, 1, 1, 1, 1, 2>(&file, &sc.forcing(&ones))?;
    }

    #[test]
    fn fixed_other_sizes_equal_the_integer_reference(sc in check::scenario(100), eight in any::<bool>()) {
        let p = if eight { Precision::Fixed8 } else { Precision::Fixed16 };
        let file = file_of(&sc, SMALL, p, 3.0)?;
        bit_exact::<3, 5, 7, 9, 11>(&file, &sc.forcing(&sc.spec(SMALL)))?;
        let one = Dims { forcing: 1, latent: 1, hidden: 1, dec_hidden: 1, output: 1 };
        let file = file_of(&sc, one, p, 3.0)?;
        bit_exact::<1, 1, 1, 1, 1>(&file, &sc.forcing(&sc.spec(one)))?;
    }

    #[test]
    fn adversarial_weights_and_inputs_at_the_limits_stay_bit_exact((sc, range) in adversarial(), eight in any::<bool>()) {
        let p = if eight { Precision::Fixed8 } else { Precision::Fixed16 };
        let spec = sc.spec(Dims::STUDY);
        let file = file_of(&sc, Dims::STUDY, p, range)?;
        bit_exact::<4, 4, 45, 62, 62>(&file, &sc.forcing(&spec))?;
    }

    #[test]
    fn fixed16_decoder_stays_within_its_derived_bound_of_f32(sc in check::scenario(300)) {
        decoder_within_bound(&sc, Precision::Fixed16, Some(2e-2))?;
    }

    #[test]
    fn fixed8_decoder_stays_within_its_derived_bound_of_f32(sc in check::scenario(300)) {
        decoder_within_bound(&sc, Precision::Fixed8, None)?;
    }

    /// The same bound and latent tolerance for the study sizes with 32 mixed play operators
    /// and an envelope (format v5): the fixed-point file against the f32 file of the same
    /// spec.
    #[test]
    fn fixed16_with_a_play_mix_stays_within_the_derived_bound_of_f32(sc in check::scenario(300)) {
        let spec = sc.spec_mixed(Dims::STUDY, 8, true);
        decoder_within_bound_play::<8>(&spec, &sc.forcing(&spec), Precision::Fixed16, Some(2e-2))?;
    }

    #[test]
    fn fixed8_with_a_play_mix_stays_within_the_derived_bound_of_f32(sc in check::scenario(300)) {
        let spec = sc.spec_mixed(Dims::STUDY, 8, true);
        decoder_within_bound_play::<8>(&spec, &sc.forcing(&spec), Precision::Fixed8, None)?;
    }
}

/// Worst latent difference (tanh units) and worst output difference relative to each DOF's
/// range (`check::output_floor` as in the equivalence tests) of `p` against f32 for `spec`.
fn worst_against_f32<const PLAY: usize>(
    spec: &rom_infer::ModelSpec,
    forcing: &[f32],
    p: Precision,
) -> (f64, f64) {
    let a =
        run_engine_play::<4, 4, 45, 62, 62, PLAY>(&encode(spec, Precision::F32).unwrap(), forcing)
            .unwrap();
    let q = run_engine_play::<4, 4, 45, 62, 62, PLAY>(&encode(spec, p).unwrap(), forcing).unwrap();
    let dz =
        a.z.iter()
            .zip(&q.z)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    let dx = check::deviation(&q.x, &a.x, 62, &check::output_floor(spec));
    (dz, dx.rel)
}

/// Eight seeded study models with 8 play operators per channel and an envelope, 300 steps of
/// forcing at its training amplitude: fixed16 and fixed8 against f32, for the play model with
/// a random play mix and, as the baseline of the same run, for the same model without it.
/// Prints the worst figures (`cargo test -p ssi-rom-tests --release -- --nocapture
/// fixed_point_error_of_a_mixed_model`) and asserts the derived decoder bound at every step,
/// and fixed16's latent tolerance, for each.
#[test]
fn fixed_point_error_of_a_mixed_model_beside_the_unmixed_one() {
    let mut worst = [[(0.0f64, 0.0f64); 2]; 2];
    for seed in 0..8u64 {
        let sc = Scenario {
            model_seed: 7000 + seed,
            lstm_gain: 1.0,
            forcing_seed: 9000 + seed,
            forcing_gain: 1.0,
            steps: 300,
        };
        let plain = sc.spec_play(Dims::STUDY, 8, true);
        let mixed = sc.spec_mixed(Dims::STUDY, 8, true);
        let forcing = sc.forcing(&plain);
        for (i, spec) in [&plain, &mixed].into_iter().enumerate() {
            for (j, (p, tol)) in [(Precision::Fixed16, Some(2e-2)), (Precision::Fixed8, None)]
                .into_iter()
                .enumerate()
            {
                decoder_within_bound_play::<8>(spec, &forcing, p, tol).unwrap();
                let (dz, dx) = worst_against_f32::<8>(spec, &forcing, p);
                worst[i][j] = (worst[i][j].0.max(dz), worst[i][j].1.max(dx));
            }
        }
    }
    for (i, name) in ["without a mix", "with a play mix"].iter().enumerate() {
        for (j, p) in ["fixed16", "fixed8"].iter().enumerate() {
            let (dz, dx) = worst[i][j];
            println!(
                "play model {name}, {p} vs f32 (8 models × 300 steps): worst |Δz| {dz:.2e}, \
                 worst |Δx| {:.2} % of the DOF's range",
                100.0 * dx
            );
        }
    }
}

/// Unit roundoff of f32.
const U: f64 = check::U32;

/// Fixed point against f32 on the same spec and forcing. At step k, with `Δz` the difference of
/// the two latents (each the exact value its decoder used), every output r obeys
///
/// |x_fix − x_f32| ≤ os_r · (Σ_k |w2_rk| · δd_k + D · 2^(e2_r − 1) + 2^(e2_r − 16)) + float_r
///
/// where `δd_k = Σ_j |w1_kj| |Δz_j| + Σ_j 2^(e1_k − 1) |z_j| + 2^(e1_k − 16) + 2⁻¹⁷ + t` bounds the
/// decoder's hidden-layer difference (tanh is 1-Lipschitz): the latent difference, the weight and
/// bias quantisation (half a step of `2^e` and of `2^(e − 15)`), the Q16 requantisation, and
/// `t = 1.77 · 2⁻¹⁵ + 3e-7` the two tanh errors (table, f32 exponential); then `dec2`'s weight
/// and bias quantisation with |d| ≤ 1. `float_r` covers the f32 engine's sums and both engines'
/// final multiply-add: `(D + 6) · u · (os_r (Σ_k |w2_rk| + |b2_r|) + |oo_r|)`.
///
/// `latent_tol` (tanh units) bounds the latents' difference, measured, not proven: for fixed16
/// the worst seen is 2.0e-3 (LSTM gain 1.58, step 65 of 196; 3e-4 at gain 1 over 5 000 steps,
/// `examples/accuracy.rs`), and an arithmetic slip (gate order, a wrong fold) gives 0.1–1, so
/// 2e-2 separates the two. fixed8's own drift reaches 5e-2, the order of a slip, so it gets no
/// latent tolerance: its decoder bound still holds at every step.
fn decoder_within_bound(
    sc: &Scenario,
    p: Precision,
    latent_tol: Option<f64>,
) -> Result<(), TestCaseError> {
    let spec = sc.spec(Dims::STUDY);
    decoder_within_bound_play::<0>(&spec, &sc.forcing(&spec), p, latent_tol)
}

/// [`decoder_within_bound`] for any study-sized `spec` with `PLAY` play operators per channel
/// (with or without a play mix) over `forcing`.
fn decoder_within_bound_play<const PLAY: usize>(
    spec: &rom_infer::ModelSpec,
    forcing: &[f32],
    p: Precision,
    latent_tol: Option<f64>,
) -> Result<(), TestCaseError> {
    let f32_file = encode(spec, Precision::F32).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let q_file = encode(spec, p).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let ra = run_engine_play::<4, 4, 45, 62, 62, PLAY>(&f32_file, forcing)
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    let rq = run_engine_play::<4, 4, 45, 62, 62, PLAY>(&q_file, forcing)
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    let raw = decode_fixed(&q_file).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let (l, d, o) = (4, 62, 62);
    let g = |v: &[f32], i: usize| f64::from(v[i]);
    let p2 = |e: i8| 2f64.powi(i32::from(e));
    let t = 1.77 / 32768.0 + 3e-7;
    for k in 0..ra.steps() {
        let za = &ra.z[k * l..(k + 1) * l];
        let zq = &rq.z[k * l..(k + 1) * l];
        let dz: Vec<f64> = za.iter().zip(zq).map(|(a, b)| (a - b).abs()).collect();
        let worst_dz = dz.iter().cloned().fold(0.0, f64::max);
        if let Some(tol) = latent_tol {
            prop_assert!(
                worst_dz <= tol,
                "step {}: latent difference {:e}",
                k,
                worst_dz
            );
        }
        let dd: Vec<f64> = (0..d)
            .map(|r| {
                let e1 = p2(raw.e_dec1[r]);
                (0..l)
                    .map(|j| g(&spec.w_dec1, r * l + j).abs() * dz[j] + 0.5 * e1 * zq[j].abs())
                    .sum::<f64>()
                    + e1 / 65536.0
                    + 2f64.powi(-17)
                    + t
            })
            .collect();
        for r in 0..o {
            let e2 = p2(raw.e_dec2[r]);
            let os = g(&spec.output_scale, r);
            let w2: Vec<f64> = (0..d).map(|c| g(&spec.w_dec2, r * d + c).abs()).collect();
            let prop: f64 = w2.iter().zip(&dd).map(|(w, dd)| w * dd).sum();
            let quant = d as f64 * 0.5 * e2 + e2 / 65536.0;
            let size = os * (w2.iter().sum::<f64>() + g(&spec.b_dec2, r).abs())
                + g(&spec.output_offset, r).abs();
            let bound = os * (prop + quant) + (d as f64 + 6.0) * U * size;
            let diff = (ra.x[k * o + r] - rq.x[k * o + r]).abs();
            prop_assert!(
                diff <= bound,
                "step {} DOF {}: |Δx| {:e} > bound {:e} (|Δz| {:e})",
                k,
                r,
                diff,
                bound,
                worst_dz
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(check::config(16))]

    /// The writer's recurrent exponents: one per gate row, never coarser than the row's input
    /// exponent, and each recurrent weight within half a step `2^(e_hh − 1)` of the spec's (the
    /// rounding FORMAT.md promises, checked on the decoded file, not on the writer's numbers).
    #[test]
    fn recurrent_weights_get_exponents_of_their_own(sc in check::scenario(50), eight in any::<bool>()) {
        let p = if eight { Precision::Fixed8 } else { Precision::Fixed16 };
        let spec = sc.spec(Dims::STUDY);
        let file = encode(&spec, p).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let raw = decode_fixed(&file).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let (back, _) = rom_infer::decode(&file).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let h = Dims::STUDY.hidden as usize;
        // Empty: every row shares its input exponent.
        let e_hh = if raw.e_hh.is_empty() { raw.e_gate.clone() } else { raw.e_hh.clone() };
        prop_assert_eq!(e_hh.len(), 4 * h);
        if !raw.e_hh.is_empty() {
            prop_assert!(raw.e_hh != raw.e_gate, "explicit exponents equal to the shared ones");
        }
        for (r, (&eh, &e)) in e_hh.iter().zip(&raw.e_gate).enumerate() {
            prop_assert!((-31..=e).contains(&eh), "row {}: e_hh {} e {}", r, eh, e);
            let half = 2f64.powi(i32::from(eh) - 1);
            for k in 0..h {
                let (w, q) = (spec.w_hh[r * h + k], back.w_hh[r * h + k]);
                prop_assert!(
                    (f64::from(w) - f64::from(q)).abs() <= half * (1.0 + 1e-6),
                    "row {} col {}: {} vs {}", r, k, w, q
                );
            }
        }
        // 8-bit weights leave room in the bound, so a random LSTM's recurrent rows, whose
        // weights are smaller than the folded forcing columns (range 8), get finer exponents.
        if eight {
            let finer = e_hh.iter().zip(&raw.e_gate).filter(|(a, b)| a < b).count();
            prop_assert!(finer > 0, "no row with a finer recurrent exponent");
        }
    }
}
