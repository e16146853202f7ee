//! The project's main job: dataset → train on the training cases → free-run the held-out
//! case → model files, `metrics.json`, `report.md` with figures, and a headline.
//!
//! Each step is a stage's function; this file only wires them and names the output files.
//! The baselines ([`crate::baseline::fit_all`]) are fitted on the same training cases and
//! scored beside the ROM on every held-out case (the first is the headline case, the others
//! are the out-of-distribution set when the dataset has one).
//! The held-out case is scored for the host model in full ([`evaluate::score::evaluate`]) and
//! for rom-infer's engine on each exported file as a plain predictor
//! ([`evaluate::score::score`]), then for the LSTM variants of the free-run ablation.

use std::path::Path;
use std::time::Instant;

use crate::baseline::fit_all;
use crate::config::{Config, LatentTargets};
use crate::data::dataset::Dataset;
use crate::error::Error;
use crate::evaluate;
use crate::evaluate::predictor::Predictor;
use crate::evaluate::windows::{check_windows, window_nmse};
use crate::export::{self, Embedded};
use crate::io::write_atomic;
use crate::model::inertia::Inertia;
use crate::report::figures::write_figures;
use crate::report::markdown::markdown;
use crate::report::metrics::{CaseNmse, EmbeddedResult, Metrics, NotExported, VariantResult};
use crate::timing::Stopwatch;
use crate::train::ablation::ablation_variants;
use crate::train::fit::{
    assemble, fit, fit_lstm, latent_data, quasi_static_cases, Checkpoints, LatentData,
};
use crate::train::progress::Progress;

/// File names inside the output directory.
pub mod files {
    /// Host model (f64, JSON, with the encoder).
    pub const HOST: &str = "model-host.json";
    /// rom-infer model file, f32 weights.
    pub const F32: &str = "model-f32.rom";
    /// rom-infer model file, int8 weights.
    pub const INT8: &str = "model-int8.rom";
    /// rom-infer model file, int16 weights and fixed-point arithmetic.
    pub const FIXED16: &str = "model-fixed16.rom";
    /// rom-infer model file, int8 weights and fixed-point arithmetic.
    pub const FIXED8: &str = "model-fixed8.rom";
    /// Metrics.
    pub const METRICS: &str = "metrics.json";
    /// Human-readable report.
    pub const REPORT: &str = "report.md";
    /// Checkpoints of every training stage (a rerun resumes from them).
    pub const CHECKPOINTS: &str = "checkpoints";
    /// The baselines, one JSON file each ([`crate::baseline::Baseline::save`]), named by
    /// [`crate::baseline::Baseline::file_name`].
    pub const BASELINES: [&str; 2] = ["baseline-static.json", "baseline-arx.json"];
    /// The static map with the model's inertia correction, written beside [`BASELINES`] for
    /// a model that has one.
    pub const BASELINE_INERTIA: &str = "baseline-static-inertia.json";

    /// The rom-infer model file of `precision` (`model-<name>.rom`; `None` for a precision
    /// this build does not name).
    pub fn model(precision: rom_infer::Precision) -> Option<&'static str> {
        use rom_infer::Precision;
        match precision {
            Precision::F32 => Some(F32),
            Precision::Int8 => Some(INT8),
            Precision::Fixed16 => Some(FIXED16),
            Precision::Fixed8 => Some(FIXED8),
            _ => None,
        }
    }
}

/// Pipeline options.
#[derive(Clone, Debug)]
pub struct Options {
    /// Train and report the ablation variants.
    pub ablation: bool,
    /// Progress bars.
    pub progress: Progress,
    /// Description of the data source for the report.
    pub data_source: String,
    /// FOM time for the held-out case, if measured.
    pub fom_seconds: Option<f64>,
}

/// Trains, evaluates and reports; returns the metrics (also written to `out`).
pub fn run(cfg: &Config, ds: &Dataset, out: &Path, opts: &Options) -> Result<Metrics, Error> {
    let t0 = Instant::now();
    ds.validate()?;
    let test = &ds.test[0];
    // Before any training, so a too-short held-out case costs nothing.
    for c in &ds.test {
        check_windows(c, &cfg.eval)?;
    }
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let ckpt_dir = out.join(files::CHECKPOINTS);
    let inertia = Inertia::for_data(cfg.inertia, ds.model.as_ref(), &ds.train[0].dof_names)?;
    let fitted = fit(
        cfg,
        &ds.train,
        inertia.as_ref(),
        &Checkpoints::In(ckpt_dir.clone()),
        opts.progress,
    )?;
    let rom = &fitted.rom;
    rom.save(&out.join(files::HOST))?;
    let t_baselines = Stopwatch::start();
    let baselines = fit_all(&ds.train, &cfg.baselines, inertia.as_ref())?;
    let baselines_seconds = t_baselines.elapsed().wall_s;
    for b in &baselines {
        b.save(&out.join(b.file_name()))?;
    }
    let refs: Vec<&dyn Predictor> = baselines.iter().map(|b| b as &dyn Predictor).collect();
    let held_out = evaluate::score::evaluate(rom, &refs, test, &cfg.eval)?;
    let preds = &held_out.predictions;
    let other_held_out = ds.test[1..]
        .iter()
        .map(|c| Ok(evaluate::score::evaluate(rom, &refs, c, &cfg.eval)?.scores))
        .collect::<Result<Vec<_>, Error>>()?;

    let mut embedded = Vec::new();
    let mut not_exported = Vec::new();
    let study = export::spec(rom).dims == rom_infer::Dims::STUDY;
    for precision in export::PRECISIONS {
        let file = files::model(precision)
            .ok_or_else(|| Error::Model(format!("no file name for precision {precision:?}")))?;
        // A precision that cannot hold this model is named in the report with the reason.
        if let Some(e) = export::left_out(rom, precision) {
            not_exported.push(NotExported {
                precision: export::precision_name(precision).into(),
                reason: e.to_string(),
            });
            continue;
        }
        let bytes = export::encode(rom, precision)?;
        write_atomic(&out.join(file), &bytes)?;
        if !study {
            // rom-infer's engine is compiled for the study's sizes only.
            continue;
        }
        let engine = Embedded::parse(&bytes)?;
        let scored = evaluate::score::score(&engine, test, &cfg.eval)?;
        let max_abs = scored
            .prediction
            .data()
            .iter()
            .zip(preds.rom.data())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let other = ds.test[1..]
            .iter()
            .map(|c| {
                Ok(CaseNmse {
                    case: c.name.clone(),
                    nmse: evaluate::score::score(&engine, c, &cfg.eval)?.nmse,
                })
            })
            .collect::<Result<Vec<_>, Error>>()?;
        embedded.push(EmbeddedResult {
            precision: export::precision_name(precision).into(),
            bytes: bytes.len(),
            rom: scored.nmse,
            max_abs_diff_vs_host_m: max_abs,
            predict_seconds: scored.elapsed.wall_s,
            predict_cpu_seconds: scored.elapsed.cpu_s,
            other_held_out: other,
        });
    }

    let mut ablation = Vec::new();
    if opts.ablation {
        // Latent data of the variants whose targets differ from the main run's, derived once
        // per kind of target.
        let mut other_targets: Vec<(LatentTargets, f64, LatentData)> = Vec::new();
        // The variants learn what the main run's autoencoder models.
        let train = quasi_static_cases(&ds.train, inertia.as_ref());
        for v in ablation_variants(&cfg.lstm) {
            let key = (v.lstm.targets, v.lstm.target_anchor);
            let latent = if key == (cfg.lstm.targets, cfg.lstm.target_anchor) {
                &fitted.latent
            } else {
                let i = match other_targets.iter().position(|(t, a, _)| (*t, *a) == key) {
                    Some(i) => i,
                    None => {
                        let d = latent_data(&rom.autoencoder, &rom.output, &train, &v.lstm);
                        other_targets.push((key.0, key.1, d));
                        other_targets.len() - 1
                    }
                };
                &other_targets[i].2
            };
            let path = ckpt_dir.join(format!("lstm-{}.ckpt.json", v.name));
            let run = fit_lstm(
                &v.lstm,
                cfg.seed,
                latent,
                Some(&path),
                &fitted.fingerprint,
                opts.progress,
                &v.name,
            )?;
            let vrom = assemble(
                &train,
                rom.output.clone(),
                rom.autoencoder.clone(),
                latent,
                run.state.best.clone(),
                run.play.clone(),
                inertia.clone(),
            )?;
            // Only the free-run NMSE: the autoencoder and its decoder bound are the main run's.
            let free_run = |c: &crate::data::case::Case| {
                window_nmse(&cfg.eval, &c.response, &vrom.predict(&c.loads), c.dt)
            };
            ablation.push(VariantResult {
                name: v.name,
                description: v.description,
                rom: free_run(test),
                lstm_seconds: run.elapsed.wall_s,
                lstm_cpu_seconds: run.elapsed.cpu_s,
                best_epoch: run.state.best_epoch,
                other_held_out: ds.test[1..]
                    .iter()
                    .map(|c| CaseNmse {
                        case: c.name.clone(),
                        nmse: free_run(c),
                    })
                    .collect(),
            });
        }
        ablation.push(VariantResult {
            name: "default".into(),
            description: format!(
                "this run: noise {} + scheduled sampling to p = {} over {} epochs (rollouts \
                 restart from truth each window: {}), {}, {} \
                 stream(s) per case, {}, {} epochs, {} latents as targets",
                cfg.lstm.feedback_noise,
                cfg.lstm.rollout_probability,
                cfg.lstm.rollout_ramp_epochs,
                cfg.lstm.restart_from_truth,
                cfg.lstm
                    .play
                    .as_ref()
                    .map_or_else(|| "no play operators".to_string(), |p| p.describe()),
                cfg.lstm.streams_per_case,
                match &rom.lstm.skip {
                    Some(s) => format!("latent skip of {} terms", s.terms()),
                    None => "no latent skip".to_string(),
                },
                cfg.lstm.epochs,
                match cfg.lstm.targets {
                    LatentTargets::Encoder => "the encoder's",
                    LatentTargets::Decoder => "the decoder's",
                }
            ),
            other_held_out: other_held_out
                .iter()
                .map(|c| CaseNmse {
                    case: c.case.clone(),
                    nmse: c.rom.clone(),
                })
                .collect(),
            rom: held_out.scores.rom.clone(),
            lstm_seconds: fitted.summary.lstm_seconds,
            lstm_cpu_seconds: fitted.summary.lstm_cpu_seconds,
            best_epoch: fitted.summary.lstm_best_epoch,
        });
    }

    let figures = write_figures(cfg, &rom.dof_names, test, preds, &fitted.summary, out);
    let metrics = Metrics {
        data_source: opts.data_source.clone(),
        train_cases: ds.train.iter().map(|c| c.name.clone()).collect(),
        held_out: held_out.scores,
        other_held_out,
        baselines_seconds,
        embedded,
        not_exported,
        training: fitted.summary,
        ablation,
        config: cfg.clone(),
        fom_seconds: opts.fom_seconds,
        pipeline_seconds: t0.elapsed().as_secs_f64(),
        dof_names: rom.dof_names.clone(),
        inertia_correction: rom.inertia.is_some(),
    };
    let json = serde_json::to_string_pretty(&metrics).map_err(|e| Error::Model(e.to_string()))?;
    write_atomic(&out.join(files::METRICS), json.as_bytes())?;
    write_atomic(
        &out.join(files::REPORT),
        markdown(&metrics, &figures).as_bytes(),
    )?;
    Ok(metrics)
}
