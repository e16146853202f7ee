//! The whole training run: normalisation → autoencoder → encoded latents → LSTM → [`Rom`],
//! with checkpoints after every epoch and a progress bar per stage.

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::config::{Config, LstmConfig};
use crate::data::case::Case;
use crate::data::dataset::check_agree;
use crate::data::envelope::Envelope;
use crate::data::scaling::Scaling;
use crate::error::Error;

use crate::model::autoencoder::Autoencoder;
use crate::model::inertia::Inertia;
use crate::model::latent_lstm::LatentLstm;
use crate::model::play::PlayBank;
use crate::model::rom::{forcing, Rom, HOST_FORMAT};
use crate::tensor::Tensor;
use crate::timing::{Elapsed, Stopwatch};
use crate::train::autoencoder::{self as ae_stage, AeState, EpochLoss};
use crate::train::checkpoint;
use crate::train::latent_lstm::{self as lstm_stage, LstmState, SeqData, SeqEpoch};
use crate::train::latent_targets::{self, TargetStats};
use crate::train::progress::{bar, Progress};
use crate::train::skip as skip_stage;

/// Where checkpoints go.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Checkpoints {
    /// In this directory (`autoencoder.ckpt.json`, `lstm.ckpt.json`); existing ones resume.
    In(PathBuf),
    /// Nowhere.
    Off,
}

/// What a run produced besides the model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainSummary {
    /// Autoencoder losses per epoch.
    pub ae_history: Vec<EpochLoss>,
    /// Epoch (0-based) whose autoencoder is used.
    pub ae_best_epoch: usize,
    /// LSTM losses per epoch.
    pub lstm_history: Vec<SeqEpoch>,
    /// Epoch (0-based) whose LSTM is used.
    pub lstm_best_epoch: usize,
    /// Wall time of the autoencoder stage in this process (s; excludes resumed epochs).
    pub ae_seconds: f64,
    /// Wall time of the LSTM stage in this process (s).
    pub lstm_seconds: f64,
    /// On-CPU time of the autoencoder stage (s; NaN where not measurable).
    pub ae_cpu_seconds: f64,
    /// On-CPU time of the LSTM stage (s).
    pub lstm_cpu_seconds: f64,
    /// The LSTM's latent targets against the encoder's latents (absent in summaries written
    /// before the targets were configurable).
    #[serde(default)]
    pub targets: Option<TargetStats>,
    /// Time spent deriving the latent targets in this process (s, wall).
    #[serde(default)]
    pub targets_seconds: f64,
}

fn fingerprint(parts: &[&str], cases: &[Case]) -> String {
    let mut h = Sha256::new();
    for p in parts {
        h.update(p.as_bytes());
        h.update([0]);
    }
    for c in cases {
        h.update(c.name.as_bytes());
        h.update((c.steps() as u64).to_le_bytes());
        // Every 7th value is plenty to tell datasets apart and keeps this fast.
        for t in [&c.loads, &c.response] {
            for v in t.data().iter().step_by(7) {
                h.update(v.to_le_bytes());
            }
        }
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// Concatenates columns `0, stride, 2·stride, …` of each tensor.
fn strided_columns(ts: &[Tensor], stride: usize) -> Tensor {
    let rows = ts[0].rows();
    let cols: usize = ts.iter().map(|t| t.cols().div_ceil(stride)).sum();
    let mut out = Tensor::zeros(rows, cols);
    let mut j = 0;
    for t in ts {
        for k in (0..t.cols()).step_by(stride) {
            out.col_mut(j).copy_from_slice(t.col(k));
            j += 1;
        }
    }
    out
}

/// What the autoencoder stage hands to the LSTM stage.
struct AeRun {
    /// The output (displacement) scaling fitted on the training cases.
    output: Scaling,
    /// The stage's final state (its `best` is the autoencoder used).
    state: AeState,
    /// Time spent in this process.
    elapsed: Elapsed,
    /// Fingerprint of configuration and data, keying the checkpoints.
    fingerprint: String,
}

/// Trains (or resumes) the autoencoder.
fn fit_autoencoder(
    cfg: &Config,
    cases: &[Case],
    ckpt: &Checkpoints,
    progress: Progress,
) -> Result<AeRun, Error> {
    let t0 = Stopwatch::start();
    let responses: Vec<&Tensor> = cases.iter().map(|c| &c.response).collect();
    let output = Scaling::fit(&responses);
    let normalised: Vec<Tensor> = responses.iter().map(|r| output.normalise(r)).collect();
    let snapshots = strided_columns(&normalised, cfg.autoencoder.stride);
    let fp = fingerprint(
        &[
            "ae",
            &cfg.seed.to_string(),
            &toml::to_string(&cfg.autoencoder).unwrap_or_default(),
        ],
        cases,
    );
    let path = match ckpt {
        Checkpoints::In(dir) => Some(dir.join("autoencoder.ckpt.json")),
        Checkpoints::Off => None,
    };
    let mut state = match &path {
        Some(p) => checkpoint::load(p, &fp)?,
        None => None,
    }
    .unwrap_or_else(|| AeState::new(&cfg.autoencoder, snapshots.rows(), cfg.seed));
    let pb = bar(progress, cfg.autoencoder.epochs, "autoencoder");
    pb.set_position(state.epoch as u64);
    ae_stage::train(
        &cfg.autoencoder,
        cfg.seed,
        &snapshots,
        &mut state,
        &mut |s| {
            if let Some(p) = &path {
                checkpoint::save(p, &fp, s)?;
            }
            if let Some(l) = s.history.last() {
                pb.set_message(format!("train {:.3e} val {:.3e}", l.train, l.val));
            }
            pb.set_position(s.epoch as u64);
            Ok(())
        },
    )?;
    pb.finish();
    Ok(AeRun {
        output,
        state,
        elapsed: t0.elapsed(),
        fingerprint: fp,
    })
}

/// Inputs of the LSTM stage derived from a trained autoencoder.
#[derive(Clone, Debug)]
pub struct LatentData {
    /// Scaling of the loads.
    pub load_scaling: Scaling,
    /// Latent scaling.
    pub latent: Scaling,
    /// Rest latent (raw).
    pub z_init: Vec<f64>,
    /// Scaled sequences (`seq.loads`: the scaled loads alone; [`fit_lstm`] adds the play
    /// outputs its configuration asks for; `seq.latent`: the normalised latent targets).
    pub seq: SeqData,
    /// How the latent targets compare with the encoder's latents.
    pub target_stats: TargetStats,
}

impl LatentData {
    /// The play operators `lcfg` asks for, on these scaled training loads (thresholds from
    /// their range, every operator starting at the scaled loads of the structure at rest), or
    /// `None`.
    ///
    /// # Errors
    /// As [`PlayBank::from_config`].
    pub fn play_bank(&self, lcfg: &LstmConfig) -> Result<Option<PlayBank>, Error> {
        let Some(p) = &lcfg.play else {
            return Ok(None);
        };
        let rest = self
            .load_scaling
            .normalise(&Tensor::zeros(self.load_scaling.len(), 1));
        let loads: Vec<&Tensor> = self.seq.loads.iter().collect();
        PlayBank::from_config(&loads, rest.data(), &p.fractions, p.directions).map(Some)
    }
}

/// Encodes the training cases, derives the LSTM's latent targets of `lcfg.targets` from the
/// encoded latents ([`latent_targets`], on every core) and fits
/// the loads' and the latent scalings (the latter on the targets).
pub fn latent_data(
    ae: &Autoencoder,
    output: &Scaling,
    cases: &[Case],
    lcfg: &LstmConfig,
) -> LatentData {
    let normalised: Vec<Tensor> = cases
        .iter()
        .map(|c| output.normalise(&c.response))
        .collect();
    let encoded: Vec<Tensor> = normalised.iter().map(|x| ae.encode(x)).collect();
    let threads = std::thread::available_parallelism().map_or(1, usize::from);
    let (z, target_stats) = latent_targets::targets(
        lcfg.targets,
        lcfg.target_anchor,
        ae,
        &normalised,
        &encoded,
        threads,
    );
    drop((normalised, encoded));
    let latent = Scaling::fit(&z.iter().collect::<Vec<_>>());
    let load_scaling = Scaling::fit(&cases.iter().map(|c| &c.loads).collect::<Vec<_>>());
    let rest = output.normalise(&Tensor::zeros(ae.dofs(), 1));
    let z_init = latent_targets::rest_target(
        lcfg.targets,
        lcfg.target_anchor,
        ae,
        rest.col(0),
        ae.encode(&rest).col(0),
    );
    let z0 = z_init
        .iter()
        .enumerate()
        .map(|(l, v)| (v - latent.offset[l]) / latent.scale[l])
        .collect();
    let seq = SeqData {
        loads: cases
            .iter()
            .map(|c| load_scaling.normalise(&c.loads))
            .collect(),
        latent: z.iter().map(|t| latent.normalise(t)).collect(),
        z0,
    };
    LatentData {
        load_scaling,
        latent,
        z_init,
        seq,
        target_stats,
    }
}

/// An LSTM stage's outcome.
#[derive(Clone, Debug)]
pub struct LstmRun {
    /// The final state (its `best` is the LSTM used).
    pub state: LstmState,
    /// The play operators whose outputs the LSTM was trained on (part of its forcing).
    pub play: Option<PlayBank>,
    /// Time spent in this process.
    pub elapsed: Elapsed,
}

/// Trains (or resumes) an LSTM on `data`.
///
/// `ckpt_path` is its checkpoint (none: no checkpoints); `fp` the autoencoder stage's
/// fingerprint, to which the LSTM configuration is added; `name` labels the progress bar.
/// `data` must hold the targets `lcfg.targets` asks for ([`latent_data`] with `lcfg`).
pub fn fit_lstm(
    lcfg: &LstmConfig,
    seed: u64,
    data: &LatentData,
    ckpt_path: Option<&Path>,
    fp: &str,
    progress: Progress,
    name: &str,
) -> Result<LstmRun, Error> {
    let t0 = Stopwatch::start();
    lcfg.validate()?;
    if data.target_stats.targets != lcfg.targets {
        return Err(Error::Config(format!(
            "lstm: the latent data holds {:?} targets, the configuration asks for {:?}",
            data.target_stats.targets, lcfg.targets
        )));
    }
    let play = data.play_bank(lcfg)?;
    // The forcing through the same function the model predicts with.
    let seq = SeqData {
        loads: data
            .seq
            .loads
            .iter()
            .map(|s| forcing(play.as_ref(), s))
            .collect(),
        ..data.seq.clone()
    };
    let width = seq.loads.first().map_or(0, Tensor::rows);
    let fp = format!("{fp}/{}", toml::to_string(lcfg).unwrap_or_default());
    let resumed = match ckpt_path {
        Some(p) => checkpoint::load(p, &fp)?,
        None => None,
    };
    let mut state = match resumed {
        Some(s) => s,
        None => {
            // The skip is fitted once, before the first epoch; a resumed run carries it in
            // the checkpoint's model.
            let skip = match &lcfg.skip {
                Some(sc) => Some(skip_stage::fit(
                    sc,
                    data.load_scaling.len(),
                    &seq.loads,
                    &seq.latent,
                    &lstm_stage::train_lengths(lcfg, &seq),
                )?),
                None => None,
            };
            LstmState::new(
                lcfg,
                width,
                data.latent.clone(),
                seed.wrapping_add(17),
                skip,
            )
        }
    };
    let pb = bar(progress, lcfg.epochs, name);
    pb.set_position(state.epoch as u64);
    if state.model.load_channels() != width {
        return Err(Error::Model(format!(
            "lstm checkpoint: forcing width {}, the configuration gives {width}",
            state.model.load_channels()
        )));
    }
    lstm_stage::train(lcfg, seed, &seq, &mut state, &mut |s| {
        if let Some(p) = ckpt_path {
            checkpoint::save(p, &fp, s)?;
        }
        if let Some(l) = s.history.last() {
            pb.set_message(format!(
                "train {:.3e} free-run val {:.3e} p_own {:.2}",
                l.train, l.val, l.rollout_probability
            ));
        }
        pb.set_position(s.epoch as u64);
        Ok(())
    })?;
    pb.finish();
    Ok(LstmRun {
        state,
        play,
        elapsed: t0.elapsed(),
    })
}

/// The model assembled from a trained autoencoder and LSTM (with the play operators its
/// forcing was built with, and the inertia correction its targets were taken without),
/// carrying the envelope of the scaled training loads.
///
/// # Errors
/// As [`Envelope::fit`] (training loads with a channel that never varies).
pub fn assemble(
    cases: &[Case],
    output: Scaling,
    ae: Autoencoder,
    data: &LatentData,
    lstm: LatentLstm,
    play: Option<PlayBank>,
    inertia: Option<Inertia>,
) -> Result<Rom, Error> {
    let envelope = Envelope::fit(&data.seq.loads.iter().collect::<Vec<_>>())?;
    Ok(Rom {
        format: HOST_FORMAT.to_string(),
        dt_s: cases[0].dt,
        dof_names: cases[0].dof_names.clone(),
        load_scaling: data.load_scaling.clone(),
        output,
        autoencoder: ae,
        lstm,
        z_init: data.z_init.clone(),
        play,
        envelope: Some(envelope),
        inertia,
    })
}

/// The training cases as the autoencoder and the LSTM see them: each response less the
/// inertia correction of its loads ([`Inertia::remove`]); the cases themselves without one.
pub fn quasi_static_cases<'a>(cases: &'a [Case], inertia: Option<&Inertia>) -> Cow<'a, [Case]> {
    match inertia {
        None => Cow::Borrowed(cases),
        Some(i) => Cow::Owned(
            cases
                .iter()
                .map(|c| Case {
                    response: i.remove(&c.response, &c.loads, c.dt),
                    ..c.clone()
                })
                .collect(),
        ),
    }
}

/// Everything [`fit`] hands back for reports and ablations.
#[derive(Clone, Debug)]
pub struct Fitted {
    /// The model.
    pub rom: Rom,
    /// Histories and timings.
    pub summary: TrainSummary,
    /// The LSTM stage's inputs (to train variants on the same autoencoder).
    pub latent: LatentData,
    /// Fingerprint of the autoencoder stage.
    pub fingerprint: String,
}

/// Trains the whole model on `cases`; with an `inertia` correction, the autoencoder and the
/// LSTM learn the responses less it ([`quasi_static_cases`]) and the model adds it back.
///
/// # Errors
/// Bad data or configuration, an unusable checkpoint, or a diverging stage
/// ([`Error::Diverged`]; the checkpoint of the last good epoch stays on disk).
pub fn fit(
    cfg: &Config,
    cases: &[Case],
    inertia: Option<&Inertia>,
    ckpt: &Checkpoints,
    progress: Progress,
) -> Result<Fitted, Error> {
    cfg.validate()?;
    if cases.is_empty() {
        return Err(Error::Data("no training cases".into()));
    }
    check_agree(cases)?;
    crate::data::sanity::check(cases)?;
    let cases = &*quasi_static_cases(cases, inertia);
    let AeRun {
        output,
        state: ae_state,
        elapsed: ae_time,
        fingerprint: fp,
    } = fit_autoencoder(cfg, cases, ckpt, progress)?;
    let t_targets = Stopwatch::start();
    let latent = latent_data(&ae_state.best, &output, cases, &cfg.lstm);
    let targets_seconds = t_targets.elapsed().wall_s;
    let lpath = match ckpt {
        Checkpoints::In(dir) => Some(dir.join("lstm.ckpt.json")),
        Checkpoints::Off => None,
    };
    let LstmRun {
        state: lstm_state,
        play,
        elapsed: lstm_time,
    } = fit_lstm(
        &cfg.lstm,
        cfg.seed,
        &latent,
        lpath.as_deref(),
        &fp,
        progress,
        "lstm",
    )?;
    let rom = assemble(
        cases,
        output,
        ae_state.best.clone(),
        &latent,
        lstm_state.best.clone(),
        play,
        inertia.cloned(),
    )?;
    Ok(Fitted {
        rom,
        summary: TrainSummary {
            ae_history: ae_state.history,
            ae_best_epoch: ae_state.best_epoch,
            lstm_history: lstm_state.history,
            lstm_best_epoch: lstm_state.best_epoch,
            ae_seconds: ae_time.wall_s,
            lstm_seconds: lstm_time.wall_s,
            ae_cpu_seconds: ae_time.cpu_s,
            lstm_cpu_seconds: lstm_time.cpu_s,
            targets: Some(latent.target_stats.clone()),
            targets_seconds,
        },
        latent,
        fingerprint: fp,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::PlayInputs;
    use crate::data::synthetic::{dataset, SyntheticSpec};
    use crate::train::latent_lstm::free_run_mse;

    #[test]
    fn an_lstm_is_refused_latent_data_of_the_other_targets() {
        use crate::config::LatentTargets;
        use rand::SeedableRng;
        let spec = SyntheticSpec {
            nodes: 3,
            cases: 2,
            duration_s: 10.0,
            dt_s: 0.02,
        };
        let ds = dataset(&spec, 4);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let ae = Autoencoder::new(ds.train[0].response.rows(), 5, 2, &mut rng);
        let output = Scaling::fit(&ds.train.iter().map(|c| &c.response).collect::<Vec<_>>());
        let mut lcfg = LstmConfig {
            targets: LatentTargets::Encoder,
            epochs: 1,
            hidden: 3,
            window: 20,
            ..LstmConfig::default()
        };
        let data = latent_data(&ae, &output, &ds.train, &lcfg);
        assert_eq!(data.target_stats.targets, LatentTargets::Encoder);
        lcfg.targets = LatentTargets::Decoder;
        let e = fit_lstm(&lcfg, 1, &data, None, "fp", Progress::Hide, "lstm").unwrap_err();
        assert!(e.to_string().contains("targets"), "{e}");
        // With matching targets it trains.
        let data = latent_data(&ae, &output, &ds.train, &lcfg);
        assert_eq!(data.target_stats.targets, LatentTargets::Decoder);
        assert!(data.target_stats.target_error <= data.target_stats.encoded_error);
        fit_lstm(&lcfg, 1, &data, None, "fp", Progress::Hide, "lstm").unwrap();
    }

    /// A small synthetic dataset of `cases` cases of `duration_s` and a configuration that
    /// trains on it in `epochs` epochs, with play operators of thresholds 0.05 and 0.3 on
    /// `directions` (0: the load channels).
    fn play_run(
        cases: usize,
        duration_s: f64,
        epochs: usize,
        hidden: usize,
        directions: usize,
    ) -> (crate::data::dataset::Dataset, Config) {
        let spec = SyntheticSpec {
            nodes: 3,
            cases,
            duration_s,
            dt_s: 0.02,
        };
        let mut cfg = Config::default();
        cfg.autoencoder.epochs = epochs;
        cfg.lstm.epochs = epochs;
        cfg.lstm.hidden = hidden;
        cfg.lstm.window = 50;
        cfg.lstm.streams_per_case = 1;
        cfg.lstm.play = Some(PlayInputs {
            fractions: vec![0.05, 0.3],
            directions,
        });
        (dataset(&spec, 4), cfg)
    }

    #[test]
    fn a_model_with_play_directions_runs_its_operators_on_the_load_combinations() {
        let (ds, cfg) = play_run(2, 20.0, 1, 4, 3);
        let f = fit(&cfg, &ds.train, None, &Checkpoints::Off, Progress::Hide).unwrap();
        let bank = f.rom.play.as_ref().unwrap();
        // Three directions in each of the two planes, two thresholds each.
        assert_eq!((bank.inputs(), bank.operators()), (6, 12));
        assert_eq!(f.rom.lstm.load_channels(), 4 + 12);
        // Input 1 is cos 60° · fx + sin 60° · my of the scaled loads; its larger threshold is
        // 0.3 of half that combination's training range, computed here by hand.
        let (c, s) = (60f64.to_radians().cos(), 60f64.to_radians().sin());
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for t in &f.latent.seq.loads {
            for k in 0..t.cols() {
                let u = c * t.get(0, k) + s * t.get(3, k);
                lo = lo.min(u);
                hi = hi.max(u);
            }
        }
        assert!((bank.thresholds[1][1] - 0.3 * 0.5 * (hi - lo)).abs() < 1e-12);
        // The model predicts through the same bank.
        let scaled = f.rom.load_scaling.normalise(&ds.train[0].loads);
        let forcing = f.rom.lstm_forcing(&scaled);
        let y = bank.transform(&scaled);
        assert_eq!(forcing.rows(), 16);
        for k in [0, 10, forcing.cols() - 1] {
            assert_eq!(&forcing.col(k)[4..], y.col(k));
        }
    }

    #[test]
    fn a_play_model_is_trained_on_the_forcing_it_predicts_with_and_carries_its_envelope() {
        let (ds, cfg) = play_run(3, 30.0, 2, 6, 0);
        let f = fit(&cfg, &ds.train, None, &Checkpoints::Off, Progress::Hide).unwrap();
        let rom = &f.rom;
        let bank = rom.play.as_ref().unwrap();
        assert_eq!(bank.operators(), 4 * 2);
        assert_eq!(rom.lstm.load_channels(), 4 * (1 + 2));
        // Thresholds are the fractions of half each scaled channel's training range.
        let scaled: Vec<&Tensor> = f.latent.seq.loads.iter().collect();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for t in &scaled {
            for k in 0..t.cols() {
                lo = lo.min(t.get(0, k));
                hi = hi.max(t.get(0, k));
            }
        }
        assert!((bank.thresholds[0][1] - 0.3 * 0.5 * (hi - lo)).abs() < 1e-12);
        // Second implementation of the free run: the trained LSTM on the training forcing
        // built here by hand (loads, then each channel's operators run from rest) scores the
        // same as the model's own prediction path, case by case.
        for (c, case) in ds.train.iter().enumerate() {
            let s = rom.load_scaling.normalise(&case.loads);
            let mut state = bank.rest_state();
            let mut by_hand = Tensor::zeros(4 + 8, s.cols());
            for k in 0..s.cols() {
                bank.step(&mut state, s.col(k));
                let col = by_hand.col_mut(k);
                col[..4].copy_from_slice(s.col(k));
                col[4..].copy_from_slice(&state);
            }
            let z = rom.predict_latent(&case.loads);
            let data = SeqData {
                loads: vec![by_hand],
                latent: vec![rom.lstm.latent_scaling.normalise(&z)],
                z0: rom.z0(),
            };
            let mse = free_run_mse(&rom.lstm, &data, &[0]);
            assert!(mse < 1e-24, "case {c}: {mse}");
            // Every training sample lies inside the envelope fitted on them.
            assert_eq!(rom.outside_envelope(&case.loads), Some(0.0));
        }
        // Far beyond the training loads: outside.
        let far = Tensor::from_fn(4, 10, |c, _| 1e3 * rom.load_scaling.scale[c]);
        assert_eq!(rom.outside_envelope(&far), Some(1.0));
    }
}
