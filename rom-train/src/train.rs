//! The training run: normalisation → autoencoder → encoded latents → LSTM → [`Rom`], with
//! checkpoints after every epoch and a progress bar.

use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::autoencoder::{self, AeState, EpochLoss};
use crate::checkpoint;
use crate::cpu::Stopwatch;
use crate::data::{Case, FORCING};
use crate::rom::{Rom, HOST_FORMAT};
use crate::scaling::Scaling;
use crate::sequence::{self, LstmConfig, LstmState, SeqData, SeqEpoch};
use crate::tensor::Tensor;
use crate::{Config, Error};

/// Whether to draw progress bars.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// Draw on stderr.
    Show,
    /// Draw nothing (tests, scripts).
    Hide,
}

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
}

fn bar(progress: Progress, len: usize, name: &str) -> ProgressBar {
    let pb = ProgressBar::with_draw_target(
        Some(len as u64),
        match progress {
            Progress::Show => ProgressDrawTarget::stderr(),
            Progress::Hide => ProgressDrawTarget::hidden(),
        },
    );
    let style =
        ProgressStyle::with_template("{prefix:>12} [{bar:30}] epoch {pos}/{len} {msg} (ETA {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> ");
    pb.set_style(style);
    pb.set_prefix(name.to_string());
    pb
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

/// Trains the autoencoder; returns the output scaling, the best autoencoder's state and the
/// time spent.
fn fit_autoencoder(
    cfg: &Config,
    cases: &[Case],
    ckpt: &Checkpoints,
    progress: Progress,
) -> Result<(Scaling, AeState, (f64, f64), String), Error> {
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
    autoencoder::train(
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
    Ok((output, state, t0.elapsed(), fp))
}

/// Inputs of the LSTM stage derived from a trained autoencoder.
#[derive(Clone, Debug)]
pub struct LatentData {
    /// Forcing scaling.
    pub forcing: Scaling,
    /// Latent scaling.
    pub latent: Scaling,
    /// Rest latent (raw).
    pub z_init: Vec<f64>,
    /// Scaled sequences.
    pub seq: SeqData,
}

/// Encodes the training cases and fits the forcing and latent scalings.
pub fn latent_data(ae: &autoencoder::Autoencoder, output: &Scaling, cases: &[Case]) -> LatentData {
    let z: Vec<Tensor> = cases
        .iter()
        .map(|c| ae.encode(&output.normalise(&c.response)))
        .collect();
    let latent = Scaling::fit(&z.iter().collect::<Vec<_>>());
    let forcing = Scaling::fit(&cases.iter().map(|c| &c.loads).collect::<Vec<_>>());
    let rest = Tensor::zeros(ae.dofs(), 1);
    let z_init = ae.encode(&output.normalise(&rest)).data().to_vec();
    let z0 = z_init
        .iter()
        .enumerate()
        .map(|(l, v)| (v - latent.offset[l]) / latent.scale[l])
        .collect();
    let seq = SeqData {
        forcing: cases.iter().map(|c| forcing.normalise(&c.loads)).collect(),
        latent: z.iter().map(|t| latent.normalise(t)).collect(),
        z0,
    };
    LatentData {
        forcing,
        latent,
        z_init,
        seq,
    }
}

/// Trains an LSTM on `data`; returns its final state and the time spent.
pub fn fit_lstm(
    lcfg: &LstmConfig,
    seed: u64,
    data: &LatentData,
    ckpt_path: Option<&Path>,
    fp: &str,
    progress: Progress,
    name: &str,
) -> Result<(LstmState, (f64, f64)), Error> {
    let t0 = Stopwatch::start();
    let fp = format!("{fp}/{}", toml::to_string(lcfg).unwrap_or_default());
    let mut state = match ckpt_path {
        Some(p) => checkpoint::load(p, &fp)?,
        None => None,
    }
    .unwrap_or_else(|| LstmState::new(lcfg, FORCING, data.latent.clone(), seed.wrapping_add(17)));
    let pb = bar(progress, lcfg.epochs, name);
    pb.set_position(state.epoch as u64);
    sequence::train(lcfg, seed, &data.seq, &mut state, &mut |s| {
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
    Ok((state, t0.elapsed()))
}

/// The model assembled from a trained autoencoder and LSTM.
pub fn assemble(
    cases: &[Case],
    output: Scaling,
    ae: autoencoder::Autoencoder,
    data: &LatentData,
    lstm: sequence::LatentLstm,
) -> Rom {
    Rom {
        format: HOST_FORMAT.to_string(),
        dt_s: cases[0].dt,
        dof_names: cases[0].dof_names.clone(),
        forcing: data.forcing.clone(),
        output,
        autoencoder: ae,
        lstm,
        z_init: data.z_init.clone(),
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

/// Trains the whole model on `cases`.
///
/// # Errors
/// Bad data or configuration, an unusable checkpoint, or a diverging stage
/// ([`Error::Diverged`]; the checkpoint of the last good epoch stays on disk).
pub fn fit(
    cfg: &Config,
    cases: &[Case],
    ckpt: &Checkpoints,
    progress: Progress,
) -> Result<Fitted, Error> {
    cfg.validate()?;
    if cases.is_empty() {
        return Err(Error::Data("no training cases".into()));
    }
    for c in cases {
        c.validate()?;
        if c.dof_names != cases[0].dof_names {
            return Err(Error::Data(format!(
                "case `{}` has {} DOFs, case `{}` has {}",
                c.name,
                c.dof_names.len(),
                cases[0].name,
                cases[0].dof_names.len()
            )));
        }
        if (c.dt - cases[0].dt).abs() > 1e-9 * cases[0].dt {
            return Err(Error::Data(format!(
                "case `{}` has dt {} s, case `{}` has {} s",
                c.name, c.dt, cases[0].name, cases[0].dt
            )));
        }
    }
    let (output, ae_state, (ae_seconds, ae_cpu_seconds), fp) =
        fit_autoencoder(cfg, cases, ckpt, progress)?;
    let latent = latent_data(&ae_state.best, &output, cases);
    let lpath = match ckpt {
        Checkpoints::In(dir) => Some(dir.join("lstm.ckpt.json")),
        Checkpoints::Off => None,
    };
    let (lstm_state, (lstm_seconds, lstm_cpu_seconds)) = fit_lstm(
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
    );
    Ok(Fitted {
        rom,
        summary: TrainSummary {
            ae_history: ae_state.history,
            ae_best_epoch: ae_state.best_epoch,
            lstm_history: lstm_state.history,
            lstm_best_epoch: lstm_state.best_epoch,
            ae_seconds,
            lstm_seconds,
            ae_cpu_seconds,
            lstm_cpu_seconds,
        },
        latent,
        fingerprint: fp,
    })
}
