//! Export to rom-infer's model file (every precision, every scaling inside, the play operators
//! and the training envelope when the model has them; rom-infer owns the format,
//! `rom-infer/FORMAT.md`), and rom-infer's engine on such a file as a [`Predictor`]
//! ([`Embedded`]), which the pipeline scores beside the host model and `predict` runs.
//!
//! A mixed play bank (play inputs that are combinations of the loads) becomes the file's play
//! mix (format version 5), which the f32 and int8 files hold; rom-infer's fixed-point
//! quantiser refuses it by name.
//!
//! rom-infer calls the loads the model's *forcing* (`Dims::forcing`, `forcing_offset`, …);
//! here they are the loads throughout, and [`spec`] maps one name onto the other.

use std::path::Path;

use rom_infer::{
    Dims, EnvelopeSpec, EnvelopeStatus, InertiaSpec, ModelSpec, PlaySpec, Precision, SkipSpec,
    StudyPlayModel,
};

use crate::error::Error;
use crate::evaluate::predictor::Predictor;
use crate::io::write_atomic;
use crate::model::play::PlayBank;
use crate::model::rom::Rom;
use crate::tensor::Tensor;

fn f32s(v: &[f64]) -> Vec<f32> {
    v.iter().map(|&x| x as f32).collect()
}

fn infer_err(e: rom_infer::Error) -> Error {
    Error::Model(format!("rom-infer: {e}"))
}

/// The model file's contents for `rom` (weights row-major, f32).
///
/// # Panics
/// If the model's play operators have different numbers of thresholds on different channels
/// or another channel count than the loads (a [`Rom`] trained by rom-train has neither);
/// [`try_spec`] returns that as an error.
pub fn spec(rom: &Rom) -> ModelSpec {
    match try_spec(rom) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    }
}

/// [`spec`], with a play bank the file format cannot hold (ragged thresholds, a channel count
/// other than the loads', a mixed bank whose operator count is not a multiple of the load
/// channels) as [`Error::Model`].
pub fn try_spec(rom: &Rom) -> Result<ModelSpec, Error> {
    let l = &rom.lstm;
    let channels = rom.load_scaling.offset.len();
    let play = match &rom.play {
        None => None,
        Some(bank) => play_spec(bank, channels)?,
    };
    let envelope = rom.envelope.as_ref().map(|e| EnvelopeSpec {
        mean: f32s(&e.mean),
        inv_cov: f32s(&e.inv_cov),
        limit: e.limit as f32,
        min: f32s(&e.min),
        max: f32s(&e.max),
    });
    let dims = Dims {
        forcing: channels as u32,
        latent: l.latent() as u32,
        hidden: l.hidden() as u32,
        dec_hidden: rom.autoencoder.dec1.n_out() as u32,
        output: rom.dofs() as u32,
    };
    // The latent skip as rom-infer stores it: each term's factor indices into the forcing
    // input `[s ; y]` (the same order as the host's exponents) and the `[latent][terms]`
    // weights.
    let skip = l.skip.as_ref().map(|s| SkipSpec {
        factors: s.factors(),
        w: f32s(&s.w.to_row_major()),
    });
    let ae = &rom.autoencoder;
    Ok(ModelSpec {
        dims,
        dt_s: rom.dt_s as f32,
        dof_names: rom.dof_names.clone(),
        forcing_offset: f32s(&rom.load_scaling.offset),
        forcing_scale: f32s(&rom.load_scaling.scale),
        latent_offset: f32s(&l.latent_scaling.offset),
        latent_scale: f32s(&l.latent_scaling.scale),
        output_offset: f32s(&rom.output.offset),
        output_scale: f32s(&rom.output.scale),
        z_init: f32s(&rom.z_init),
        w_ih: f32s(&l.cell.w_ih.to_row_major()),
        w_hh: f32s(&l.cell.w_hh.to_row_major()),
        b: f32s(l.cell.b.data()),
        w_head: f32s(&l.head.w.to_row_major()),
        b_head: f32s(l.head.b.data()),
        w_dec1: f32s(&ae.dec1.w.to_row_major()),
        b_dec1: f32s(ae.dec1.b.data()),
        w_dec2: f32s(&ae.dec2.w.to_row_major()),
        b_dec2: f32s(ae.dec2.b.data()),
        play,
        envelope,
        skip,
        inertia: rom.inertia.as_ref().map(|i| InertiaSpec {
            w: f32s(&i.scaled_weights(&rom.load_scaling, rom.dt_s)),
        }),
    })
}

/// The play bank as the file holds it: the same number of thresholds on every channel,
/// channel-major, f32 scaled units; an empty bank (no thresholds) is no play stage. A mixed
/// bank goes through [`mixed_play_spec`].
fn play_spec(bank: &PlayBank, channels: usize) -> Result<Option<PlaySpec>, Error> {
    if bank.channels() != channels {
        return Err(Error::Model(format!(
            "play operators on {} channels, the loads have {channels}",
            bank.channels()
        )));
    }
    if let Some(mix) = &bank.mix {
        return mixed_play_spec(bank, mix, channels);
    }
    let p = bank.thresholds.first().map_or(0, Vec::len);
    if let Some((c, t)) = bank
        .thresholds
        .iter()
        .enumerate()
        .find(|(_, t)| t.len() != p)
    {
        return Err(Error::Model(format!(
            "play operators: {} thresholds on channel {c}, {p} on channel 0; the model file \
             needs the same number on every channel",
            t.len()
        )));
    }
    Ok((p > 0).then(|| PlaySpec {
        per_channel: p,
        thresholds: thresholds_f32(bank),
        rest: f32s(&bank.rest),
        mix: None,
    }))
}

/// The bank's thresholds in output order (input-major), as the file's f32.
fn thresholds_f32(bank: &PlayBank) -> Vec<f32> {
    bank.thresholds
        .iter()
        .flatten()
        .map(|&r| r as f32)
        .collect()
}

/// A mixed bank as the file's play mix: the file has `F · P` operators (`F` load channels),
/// each with its own row of `F` weights, so the bank's `inputs · T` outputs (input-major, `T`
/// thresholds per input) become the file's operators in the same order: output `o = i · T + t`
/// is operator `o`, weights `mix[i]`, threshold `thresholds[i][t]`. The file's `P` is then
/// `inputs · T / F`, which needs the same `T` on every input and a multiple of `F` operators.
fn mixed_play_spec(
    bank: &PlayBank,
    mix: &[Vec<f64>],
    channels: usize,
) -> Result<Option<PlaySpec>, Error> {
    let Some(t) = bank.per_input() else {
        let counts: Vec<usize> = bank.thresholds.iter().map(Vec::len).collect();
        return Err(Error::Model(format!(
            "mixed play operators: thresholds per combination {counts:?}; the model file needs \
             the same number on every combination"
        )));
    };
    let operators = bank.operators();
    if operators % channels != 0 {
        return Err(Error::Model(format!(
            "mixed play operators: {} combinations × {t} thresholds = {operators} operators, \
             not a multiple of the {channels} load channels the model file groups them by",
            bank.inputs()
        )));
    }
    if operators == 0 {
        return Ok(None);
    }
    Ok(Some(PlaySpec {
        per_channel: operators / channels,
        thresholds: thresholds_f32(bank),
        rest: f32s(&bank.rest),
        mix: Some(
            mix.iter()
                .zip(&bank.thresholds)
                .flat_map(|(w, rs)| rs.iter().flat_map(move |_| f32s(w)))
                .collect(),
        ),
    }))
}

/// Encodes `rom` as a rom-infer model file.
pub fn encode(rom: &Rom, precision: Precision) -> Result<Vec<u8>, Error> {
    rom_infer::encode(&try_spec(rom)?, precision).map_err(infer_err)
}

/// Writes the model file; returns its size in bytes.
pub fn write(rom: &Rom, precision: Precision, path: &Path) -> Result<usize, Error> {
    let bytes = encode(rom, precision)?;
    write_atomic(path, &bytes)?;
    Ok(bytes.len())
}

/// Play operators per channel that [`Embedded`] runs: rom-infer compiles one engine per count.
/// 0 to 8 for banks on the load channels; 12, 16, 24 and 32 for mixed banks of `2k` bending-
/// plane directions ([`crate::model::play::plane_directions`]) with 8 thresholds each on the
/// 4 loads (k = 3, 4, 6, 8: 48, 64, 96 and 128 operators).
pub const EMBEDDED_PLAY_COUNTS: [usize; 13] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 24, 32];

/// One compiled engine per supported play count (the count is a const generic of rom-infer's
/// model type).
#[derive(Clone, Copy, Debug)]
enum Engine<'a> {
    P0(StudyPlayModel<'a, 0>),
    P1(StudyPlayModel<'a, 1>),
    P2(StudyPlayModel<'a, 2>),
    P3(StudyPlayModel<'a, 3>),
    P4(StudyPlayModel<'a, 4>),
    P5(StudyPlayModel<'a, 5>),
    P6(StudyPlayModel<'a, 6>),
    P7(StudyPlayModel<'a, 7>),
    P8(StudyPlayModel<'a, 8>),
    P12(StudyPlayModel<'a, 12>),
    P16(StudyPlayModel<'a, 16>),
    P24(StudyPlayModel<'a, 24>),
    P32(StudyPlayModel<'a, 32>),
}

/// `$body` with `$m` bound to the engine's model, whatever its play count.
macro_rules! with_model {
    ($engine:expr, $m:ident => $body:expr) => {
        match $engine {
            Engine::P0($m) => $body,
            Engine::P1($m) => $body,
            Engine::P2($m) => $body,
            Engine::P3($m) => $body,
            Engine::P4($m) => $body,
            Engine::P5($m) => $body,
            Engine::P6($m) => $body,
            Engine::P7($m) => $body,
            Engine::P8($m) => $body,
            Engine::P12($m) => $body,
            Engine::P16($m) => $body,
            Engine::P24($m) => $body,
            Engine::P32($m) => $body,
        }
    };
}

/// rom-infer's engine on a model file, validated once by [`Embedded::parse`].
///
/// The engine is compiled for the study's sizes (4, 4, 45, 62, 62) and for 0 to 8, 12, 16, 24
/// and 32 play operators per channel ([`EMBEDDED_PLAY_COUNTS`]); a file of other sizes is
/// rejected with its dimensions.
#[derive(Clone, Copy, Debug)]
pub struct Embedded<'a> {
    engine: Engine<'a>,
}

/// An engine run: displacements and, per step, where the forcing lay relative to the file's
/// training envelope.
#[derive(Clone, Debug)]
pub struct EmbeddedRun {
    /// Displacements `output × steps` (m).
    pub displacements: Tensor,
    /// Per step: the forcing was outside the envelope; `None` if the file has no envelope.
    pub outside: Option<Vec<bool>>,
}

impl EmbeddedRun {
    /// Fraction of the steps whose forcing was outside the envelope (`None` without one; 0 for
    /// no steps).
    pub fn outside_fraction(&self) -> Option<f64> {
        let o = self.outside.as_ref()?;
        if o.is_empty() {
            return Some(0.0);
        }
        Some(o.iter().filter(|&&v| v).count() as f64 / o.len() as f64)
    }
}

impl<'a> Embedded<'a> {
    /// Validates the model file `bytes` (magic, version, CRC, dimensions, values) once.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, Error> {
        fn load<'a, const P: usize>(b: &'a [u8]) -> Result<StudyPlayModel<'a, P>, Error> {
            StudyPlayModel::<P>::from_bytes(b).map_err(infer_err)
        }
        let play = match StudyPlayModel::<0>::from_bytes(bytes) {
            Ok(m) => {
                return Ok(Self {
                    engine: Engine::P0(m),
                })
            }
            Err(rom_infer::Error::DimensionMismatch {
                field: "play",
                found,
                ..
            }) => found,
            Err(e) => return Err(infer_err(e)),
        };
        let engine = match play {
            1 => Engine::P1(load(bytes)?),
            2 => Engine::P2(load(bytes)?),
            3 => Engine::P3(load(bytes)?),
            4 => Engine::P4(load(bytes)?),
            5 => Engine::P5(load(bytes)?),
            6 => Engine::P6(load(bytes)?),
            7 => Engine::P7(load(bytes)?),
            8 => Engine::P8(load(bytes)?),
            12 => Engine::P12(load(bytes)?),
            16 => Engine::P16(load(bytes)?),
            24 => Engine::P24(load(bytes)?),
            32 => Engine::P32(load(bytes)?),
            p => {
                return Err(Error::Model(format!(
                    "rom-infer: the model file has {p} play operators per channel; this build \
                     runs {EMBEDDED_PLAY_COUNTS:?}"
                )))
            }
        };
        Ok(Self { engine })
    }

    /// The file's weight precision.
    pub fn precision(&self) -> Precision {
        with_model!(&self.engine, m => m.precision())
    }

    /// The sample period the model was trained for (s).
    pub fn dt_s(&self) -> f64 {
        f64::from(with_model!(&self.engine, m => m.dt_s()))
    }

    /// The output DOF names.
    pub fn dof_names(&self) -> Vec<String> {
        with_model!(&self.engine, m => m.dof_names().map(str::to_string).collect())
    }

    /// Play operators per load channel (0: none).
    pub fn play_count(&self) -> usize {
        with_model!(&self.engine, m => m.play_count())
    }

    /// Whether the file carries a training envelope of the loads.
    pub fn has_envelope(&self) -> bool {
        with_model!(&self.engine, m => m.has_envelope())
    }

    /// Runs the engine from rest over `loads` (`load channels × steps`, SI); displacements
    /// `output × steps` (m).
    ///
    /// # Errors
    /// [`Error::Data`] when `loads` has another number of channels than the model.
    pub fn run(&self, loads: &Tensor) -> Result<Tensor, Error> {
        Ok(self.run_flagged(loads)?.displacements)
    }

    /// [`Embedded::run`] that also records, per step, whether the loads were outside the
    /// file's training envelope (rom-infer's per-step flag, the one firmware raises).
    ///
    /// # Errors
    /// [`Error::Data`] when `loads` has another number of channels than the model.
    pub fn run_flagged(&self, loads: &Tensor) -> Result<EmbeddedRun, Error> {
        with_model!(&self.engine, m => run_model(m, loads))
    }
}

fn run_model<const P: usize>(
    model: &StudyPlayModel<'_, P>,
    loads: &Tensor,
) -> Result<EmbeddedRun, Error> {
    let channels = model.dims().forcing as usize;
    if loads.rows() != channels {
        return Err(Error::Data(format!(
            "{} load channels, the model file has {channels}",
            loads.rows()
        )));
    }
    let mut state = model.new_state();
    let mut x = Tensor::zeros(model.dims().output as usize, loads.cols());
    let mut outside = model
        .has_envelope()
        .then(|| Vec::with_capacity(loads.cols()));
    for k in 0..loads.cols() {
        let col = loads.col(k);
        let y = model.step(&mut state, &std::array::from_fn(|i| col[i] as f32));
        for (d, v) in x.col_mut(k).iter_mut().zip(y) {
            *d = f64::from(*v);
        }
        if let Some(o) = &mut outside {
            o.push(matches!(state.envelope(), EnvelopeStatus::Outside { .. }));
        }
    }
    Ok(EmbeddedRun {
        displacements: x,
        outside,
    })
}

impl Predictor for Embedded<'_> {
    fn label(&self) -> String {
        format!("ROM, rom-infer {}", precision_name(self.precision()))
    }

    fn predict(&self, loads: &Tensor) -> Result<Tensor, Error> {
        self.run(loads)
    }
}

/// Every precision rom-infer runs, in the order the pipeline writes and reports them (f32
/// first: the others are compared with it).
pub const PRECISIONS: [Precision; 4] = [
    Precision::F32,
    Precision::Int8,
    Precision::Fixed16,
    Precision::Fixed8,
];

/// Whether rom-infer can write `rom` in `precision`: `Ok(())` exactly when [`encode`] would
/// succeed, else its error (rom-infer's own checks and quantiser, [`ModelSpec::fits`]; e.g.
/// weights too large for every fixed-point row exponent). It costs about an encode.
pub fn fits(rom: &Rom, precision: Precision) -> Result<(), Error> {
    try_spec(rom)?.fits(precision).map_err(infer_err)
}

/// Why a file of `rom` in `precision` is left out, or `None` when it is written: rom-infer's
/// reason ([`fits`]) for a precision narrower than f32 that cannot hold this model. f32 is
/// never left out: every other precision is compared with it, so a model it cannot hold fails
/// when it is encoded.
pub fn left_out(rom: &Rom, precision: Precision) -> Option<Error> {
    if precision == Precision::F32 {
        return None;
    }
    fits(rom, precision).err()
}

/// The precision's name as the report and `metrics.json` write it (`f32`, `int8`, `fixed16`,
/// `fixed8`; `unknown` for a precision newer than this build names).
pub fn precision_name(p: Precision) -> &'static str {
    match p {
        Precision::F32 => "f32",
        Precision::Int8 => "int8",
        Precision::Fixed16 => "fixed16",
        Precision::Fixed8 => "fixed8",
        _ => "unknown",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::envelope::Envelope;
    use crate::model::autoencoder::Autoencoder;
    use crate::model::latent_lstm::LatentLstm;
    use crate::model::rom::tests::random_rom;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// Loads `4 × steps` around the scaling's offsets: two sines per channel of amplitude
    /// `amp` scaled units.
    fn loads(rom: &Rom, steps: usize, amp: f64, phase: f64) -> Tensor {
        let s = &rom.load_scaling;
        Tensor::from_fn(4, steps, |c, k| {
            let t = k as f64 * 0.05;
            let v = (0.3 * t + phase * (c + 1) as f64).sin() + 0.5 * (1.1 * t + c as f64).sin();
            s.offset[c] + s.scale[c] * amp * v
        })
    }

    #[test]
    fn play_and_envelope_models_run_in_rom_infer_as_on_the_host() {
        // A study-sized host model with P ∈ {0, 4, 8} play operators and an envelope fitted on
        // a quieter history; rom-infer's f32 engine against the host's f64 `Rom::predict`
        // (a second implementation) to 1e-4 of each DOF's range, and its per-step flag against
        // `Envelope::contains` except within f32 rounding of the boundary.
        for p in [0usize, 4, 8] {
            let mut rng = ChaCha8Rng::seed_from_u64(11 + p as u64);
            let mut rom = random_rom(7, 4, 4, 45, 62);
            rom.autoencoder = Autoencoder::new(62, 62, 4, &mut rng);
            let latent_scaling = rom.lstm.latent_scaling.clone();
            rom.lstm = LatentLstm::new(4 * (1 + p), latent_scaling, 45, &mut rng);
            let rest: Vec<f64> = (0..4).map(|c| -0.02 * c as f64).collect();
            rom.play = (p > 0).then(|| {
                let r: Vec<f64> = (0..p).map(|j| 0.25 * j as f64).collect();
                PlayBank::new(vec![r; 4], rest.clone()).unwrap()
            });
            let train = rom.load_scaling.normalise(&loads(&rom, 2000, 0.8, 0.3));
            rom.envelope = Some(Envelope::fit(&[&train]).unwrap());
            let test = loads(&rom, 1500, 1.0, 0.7);
            let host = rom.predict(&test);
            let file = encode(&rom, Precision::F32).unwrap();
            let run = Embedded::parse(&file).unwrap().run_flagged(&test).unwrap();
            for d in 0..62 {
                let row: Vec<f64> = (0..test.cols()).map(|k| host.col(k)[d]).collect();
                let lo = row.iter().cloned().fold(f64::INFINITY, f64::min);
                let hi = row.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                for (k, h) in row.iter().enumerate() {
                    let e = (run.displacements.col(k)[d] - h).abs() / (hi - lo);
                    assert!(e < 1e-4, "P = {p}, DOF {d}, step {k}: {e:e} of the range");
                }
            }
            let env = rom.envelope.as_ref().unwrap();
            let s = rom.load_scaling.normalise(&test);
            let flags = run.outside.as_ref().unwrap();
            let mut outside = 0;
            for (k, &flag) in flags.iter().enumerate() {
                let col = s.col(k);
                let host_out = !env.contains(col);
                outside += usize::from(host_out);
                // f32 rounding of s (≈ 1e-7 relative) moves the distance by ~1e-6 of it.
                let near = (env.distance(col) - env.limit).abs() < 1e-5 * env.limit
                    || col
                        .iter()
                        .zip(env.min.iter().zip(&env.max))
                        .any(|(v, (a, b))| (v - a).abs() < 1e-5 || (v - b).abs() < 1e-5);
                assert!(flag == host_out || near, "P = {p}, step {k}");
            }
            assert!(outside > 50 && outside < 1400, "P = {p}: {outside} outside");
            let frac = run.outside_fraction().unwrap();
            assert!((frac - outside as f64 / 1500.0).abs() < 0.01);
        }
    }

    /// The largest |engine − host| / range over DOFs and steps (each DOF's range over the
    /// host's run).
    fn worst_relative(host: &Tensor, engine: &Tensor) -> f64 {
        let mut worst = 0.0f64;
        for d in 0..host.rows() {
            let row: Vec<f64> = (0..host.cols()).map(|k| host.col(k)[d]).collect();
            let lo = row.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = row.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            for (k, h) in row.iter().enumerate() {
                worst = worst.max((engine.col(k)[d] - h).abs() / (hi - lo));
            }
        }
        worst
    }

    #[test]
    fn mixed_play_banks_run_in_rom_infer_as_on_the_host() {
        // Study-sized host models whose play inputs are the 2k bending-plane directions of the
        // scaled loads (k = 2, 4, 6), 8 thresholds each from the range of each direction over a
        // training history: 32, 64 and 96 operators, so P = 8, 16, 24 in the file (version 5).
        // rom-infer's f32 engine against the host's f64 `Rom::predict` (a second
        // implementation) to 1e-4 of each DOF's range, as for the banks on the channels; the
        // int8 file within `int8_costs_a_few_percent_of_the_output_range_at_most`'s 6 % of the
        // range against the f32 file of the same model (int8 leaves the play stage in f32).
        use crate::model::play::plane_directions;
        let fractions: Vec<f64> = (0..8).map(|j| 0.15 * j as f64).collect();
        for (k, p) in [(2usize, 8usize), (4, 16), (6, 24)] {
            let mut rng = ChaCha8Rng::seed_from_u64(40 + k as u64);
            let mut rom = random_rom(7, 4, 4, 45, 62);
            rom.autoencoder = Autoencoder::new(62, 62, 4, &mut rng);
            let latent_scaling = rom.lstm.latent_scaling.clone();
            rom.lstm = LatentLstm::new(4 * (1 + p), latent_scaling, 45, &mut rng);
            let rest: Vec<f64> = (0..4).map(|c| 0.03 * c as f64 - 0.05).collect();
            let train = rom.load_scaling.normalise(&loads(&rom, 2000, 0.8, 0.3));
            let bank =
                PlayBank::from_range_of(&[&train], &rest, &fractions, Some(plane_directions(k)))
                    .unwrap();
            assert_eq!(bank.operators(), 4 * p);
            rom.play = Some(bank.clone());
            let spec = try_spec(&rom).unwrap();
            let play = spec.play.as_ref().unwrap();
            assert_eq!(play.per_channel, p);
            // Bank output o = i · T + t is file operator o: its weights are mix[i], its
            // threshold thresholds[i][t].
            let mix = play.mix.as_ref().unwrap();
            for o in 0..4 * p {
                let (i, t) = (o / 8, o % 8);
                assert_eq!(play.thresholds[o], bank.thresholds[i][t] as f32);
                for c in 0..4 {
                    assert_eq!(mix[o * 4 + c], bank.mix.as_ref().unwrap()[i][c] as f32);
                }
            }
            let test = loads(&rom, 1500, 1.0, 0.7);
            let host = rom.predict(&test);
            let file = encode(&rom, Precision::F32).unwrap();
            assert_eq!(file[4], 5, "a mixed bank needs format version 5");
            let f32_run = Embedded::parse(&file).unwrap().run(&test).unwrap();
            let e = worst_relative(&host, &f32_run);
            assert!(e < 1e-4, "k = {k}, P = {p}: f32 {e:e} of the range");
            let int8 = encode(&rom, Precision::Int8).unwrap();
            let engine = Embedded::parse(&int8).unwrap();
            assert_eq!(engine.play_count(), p);
            let e = worst_relative(&f32_run, &engine.run(&test).unwrap());
            assert!(e < 0.06, "k = {k}, P = {p}: int8 {e:e} of the range");
            // The fixed-point files hold the mix too (rom-infer verifies their arithmetic):
            // here each file's engine against the f32 file's, fixed16 within 2 % of the range
            // and fixed8 within 10 % (measured: 0.26–0.83 % and 3.5–5.3 % for k = 2, 4, 6).
            for (precision, tol) in [(Precision::Fixed16, 0.02), (Precision::Fixed8, 0.10)] {
                fits(&rom, precision).unwrap();
                let file = encode(&rom, precision).unwrap();
                let (spec, read) = rom_infer::decode(&file).unwrap();
                assert_eq!(read, precision);
                assert!(spec.play.as_ref().unwrap().mix.is_some());
                let run = Embedded::parse(&file).unwrap().run(&test).unwrap();
                let e = worst_relative(&f32_run, &run);
                assert!(
                    e < tol,
                    "k = {k}, P = {p}: {precision:?} {e:e} of the range"
                );
            }
        }
    }

    #[test]
    fn a_bank_on_the_channels_is_written_as_before_and_mixed_banks_that_do_not_fit_are_refused() {
        // A bank on the channels gives the file the version-4 encoder wrote: version 4, no mix,
        // and the same bytes as the mixed bank whose combinations are the channels themselves
        // except for the version and the version-5 mix field.
        let mut rom = random_rom(5, 4, 3, 5, 8);
        let latent_scaling = rom.lstm.latent_scaling.clone();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        rom.lstm = LatentLstm::new(4 * 3, latent_scaling, 5, &mut rng);
        let thresholds = vec![vec![0.0, 0.4]; 4];
        let rest = vec![0.1, -0.2, 0.0, 0.3];
        rom.play = Some(PlayBank::new(thresholds.clone(), rest.clone()).unwrap());
        let plain = encode(&rom, Precision::F32).unwrap();
        assert_eq!(plain[4], 4);
        let spec = try_spec(&rom).unwrap();
        assert_eq!(spec.play.as_ref().unwrap().mix, None);
        assert_eq!(plain, rom_infer::encode(&spec, Precision::F32).unwrap());
        let identity: Vec<Vec<f64>> = (0..4)
            .map(|i| (0..4).map(|c| if c == i { 1.0 } else { 0.0 }).collect())
            .collect();
        rom.play = Some(PlayBank::mixed(identity, thresholds, rest.clone()).unwrap());
        let mixed = try_spec(&rom).unwrap();
        let unmixed = ModelSpec {
            play: mixed.play.clone().map(|p| PlaySpec { mix: None, ..p }),
            ..mixed.clone()
        };
        assert_eq!(
            unmixed, spec,
            "the identity mix is the bank on the channels"
        );
        let file = encode(&rom, Precision::F32).unwrap();
        assert_eq!(file[4], 5);
        // Up to the version byte the two files agree until the CRC of the version-4 file,
        // which the version-5 one replaces by its mix field and its own CRC.
        let n = plain.len() - 4;
        assert_eq!(file[..4], plain[..4]);
        assert_eq!(file[5..n], plain[5..n]);
        // 3 combinations × 2 thresholds = 6 operators on 4 channels: no whole P.
        let three = plane_rows(3);
        rom.play = Some(PlayBank::mixed(three, vec![vec![0.1, 0.2]; 3], rest.clone()).unwrap());
        let e = try_spec(&rom).unwrap_err().to_string();
        assert!(e.contains("6 operators") && e.contains("multiple"), "{e}");
        // Ragged thresholds over the combinations.
        let thresholds = vec![vec![0.1, 0.2], vec![0.3], vec![0.1, 0.2], vec![0.1]];
        rom.play = Some(PlayBank::mixed(plane_rows(4), thresholds, rest).unwrap());
        let e = try_spec(&rom).unwrap_err().to_string();
        assert!(e.contains("same number on every combination"), "{e}");
    }

    /// `n` combinations of the four loads, each a single load (load `i % 4` for row `i`).
    fn plane_rows(n: usize) -> Vec<Vec<f64>> {
        (0..n)
            .map(|i| (0..4).map(|c| if c == i % 4 { 1.0 } else { 0.0 }).collect())
            .collect()
    }

    #[test]
    fn the_latent_skip_goes_into_the_file_term_by_term() {
        // A host skip over [s ; y] (4 loads, 2 play operators per channel: 12 entries), cubic,
        // at most linear in the play outputs (35 load terms, 8 play outputs times the 15
        // load terms of degree ≤ 2): the file holds each term's factor
        // indices as `LatentSkip::factors` lists them and the weights row-major, exactly (f32);
        // int8 as their per-row quantisation.
        use crate::baseline::poly::monomials;
        use crate::model::skip::LatentSkip;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut rom = random_rom(7, 4, 4, 6, 8);
        let latent_scaling = rom.lstm.latent_scaling.clone();
        rom.lstm = LatentLstm::new(4 * 3, latent_scaling, 6, &mut rng);
        rom.play = Some(PlayBank::new(vec![vec![0.0, 0.5]; 4], vec![0.0; 4]).unwrap());
        let mut skip = LatentSkip::zeros(monomials(12, 3, 4, 1), 4);
        for t in 0..skip.terms() {
            for l in 0..4 {
                skip.w.set(l, t, 1e-4 * (t as f64 - 3.0 * l as f64));
            }
        }
        rom.lstm.skip = Some(skip.clone());
        let (back, _) = rom_infer::decode(&encode(&rom, Precision::F32).unwrap()).unwrap();
        let file_skip = back.skip.expect("the file has the skip");
        assert_eq!(file_skip.factors, skip.factors());
        assert_eq!(file_skip.terms(), 35 + 8 * 15);
        let t = skip.terms();
        for l in 0..4 {
            for k in 0..t {
                assert_eq!(
                    f64::from(file_skip.w[l * t + k]),
                    f64::from(skip.w.get(l, k) as f32)
                );
            }
        }
        for p in [Precision::Int8, Precision::Fixed16, Precision::Fixed8] {
            let (back, _) = rom_infer::decode(&encode(&rom, p).unwrap()).unwrap();
            let back = back.skip.expect("every precision keeps the skip");
            assert_eq!(back.factors, skip.factors(), "{p:?}");
        }
    }

    #[test]
    fn fits_says_what_encode_does() {
        // A decoder weight no fixed-point row exponent can hold: f32 and int8 still fit, the
        // fixed-point precisions are refused with encode's own error, naming the layer.
        let mut rom = random_rom(5, 4, 3, 5, 8);
        for p in PRECISIONS {
            fits(&rom, p).unwrap();
        }
        rom.autoencoder.dec1.w.set(0, 0, 1.0e12);
        for p in PRECISIONS {
            match (fits(&rom, p), encode(&rom, p)) {
                (Ok(()), Ok(_)) => assert!(!p.is_fixed(), "{p:?}"),
                (Err(a), Err(b)) => {
                    assert!(p.is_fixed(), "{p:?}");
                    assert_eq!(a.to_string(), b.to_string());
                    assert!(a.to_string().contains("w_dec1"), "{a}");
                }
                (a, b) => panic!("{p:?}: fits {a:?}, encode {:?}", b.map(|f| f.len())),
            }
            // The pipeline and `train` leave out exactly the precisions that do not fit.
            assert_eq!(left_out(&rom, p).is_some(), p.is_fixed(), "{p:?}");
        }
    }

    #[test]
    fn ragged_play_banks_are_refused_by_name() {
        let mut rom = random_rom(5, 2, 3, 5, 8);
        rom.play = Some(PlayBank::new(vec![vec![0.1, 0.2], vec![0.3]], vec![0.0, 0.0]).unwrap());
        let e = try_spec(&rom).unwrap_err().to_string();
        assert!(e.contains("1 thresholds on channel 1"), "{e}");
    }

    #[test]
    fn the_file_records_the_models_own_sizes() {
        // A load width other than fom-sim's 4 channels: the header must say 2, as the
        // weights (w_ih has 4·hidden × (2 + latent) entries) and the loads' scaling do.
        for channels in [2, 4] {
            let r = random_rom(5, channels, 3, 5, 8);
            let (back, _) = rom_infer::decode(&encode(&r, Precision::F32).unwrap()).unwrap();
            let d = back.dims;
            assert_eq!(
                (d.forcing, d.latent, d.hidden, d.dec_hidden, d.output),
                (channels as u32, 3, 5, 6, 8)
            );
            assert_eq!(back.forcing_scale.len(), channels);
            assert_eq!(back.w_ih.len(), 4 * 5 * (channels + 3));
        }
    }
}
