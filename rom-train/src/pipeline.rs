//! The project's main job: dataset → train on the training cases → free-run the held-out
//! case → report, model files and a headline.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use rom_infer::Precision;
use serde::{Deserialize, Serialize};

use crate::cpu::Stopwatch;
use crate::data::{Case, Dataset};
use crate::eval::window_steps;
use crate::metrics::{evaluate, CaseEval, WindowNmse};
use crate::sequence::LstmConfig;
use crate::train::{self, Checkpoints, Progress, TrainSummary};
use crate::{export, report, Config, Error, Rom};

/// File names inside the output directory.
pub mod files {
    /// Host model (f64, JSON, with the encoder).
    pub const HOST: &str = "model-host.json";
    /// rom-infer model file, f32 weights.
    pub const F32: &str = "model-f32.rom";
    /// rom-infer model file, int8 weights.
    pub const INT8: &str = "model-int8.rom";
    /// Metrics.
    pub const METRICS: &str = "metrics.json";
    /// Human-readable report.
    pub const REPORT: &str = "report.md";
}

/// A variant of the LSTM stage trained on the same autoencoder, to show what each free-run
/// measure buys.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Variant {
    /// Short name.
    pub name: String,
    /// What differs from the main configuration.
    pub description: String,
    /// Its LSTM configuration.
    pub lstm: LstmConfig,
}

/// The study's setup and one step towards ours, derived from `base`.
pub fn ablation_variants(base: &LstmConfig) -> Vec<Variant> {
    let teacher = LstmConfig {
        feedback_noise: 0.0,
        rollout_probability: 0.0,
        ..base.clone()
    };
    let noise = LstmConfig {
        rollout_probability: 0.0,
        ..base.clone()
    };
    let half = LstmConfig {
        rollout_probability: 0.5,
        ..base.clone()
    };
    let mut v = vec![
        Variant {
            name: "teacher-forcing".into(),
            description: "study: pure teacher forcing, no noise, no own-prediction feeds".into(),
            lstm: teacher,
        },
        Variant {
            name: "noise".into(),
            description: format!(
                "teacher forcing + N(0, {}²) noise on the fed latent",
                base.feedback_noise
            ),
            lstm: noise,
        },
    ];
    if base.rollout_probability != 0.5 {
        v.push(Variant {
            name: "sampling-0.5".into(),
            description: "noise + scheduled sampling to p = 0.5".into(),
            lstm: half,
        });
    }
    v
}

/// Result of one ablation variant on the held-out case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VariantResult {
    /// Variant name.
    pub name: String,
    /// What it is.
    pub description: String,
    /// Free-run NMSE on the held-out case.
    pub rom: WindowNmse,
    /// Training wall time (s).
    pub lstm_seconds: f64,
    /// Training on-CPU time (s).
    pub lstm_cpu_seconds: f64,
    /// Best epoch (0-based).
    pub best_epoch: usize,
}

/// The embedded engine on the held-out case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EmbeddedResult {
    /// `f32` or `int8`.
    pub precision: String,
    /// File size (bytes).
    pub bytes: usize,
    /// NMSE against the FOM.
    pub rom: WindowNmse,
    /// Largest |embedded − host| over all DOFs and steps (m).
    pub max_abs_diff_vs_host_m: f64,
    /// Wall time for the whole held-out history (s).
    pub predict_seconds: f64,
    /// The same, on-CPU time (s).
    pub predict_cpu_seconds: f64,
}

/// Everything the pipeline measured (`metrics.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Where the data came from.
    pub data_source: String,
    /// Training case names.
    pub train_cases: Vec<String>,
    /// The main model on the held-out case (host, f64).
    pub held_out: CaseEval,
    /// The exported model files run by rom-infer.
    pub embedded: Vec<EmbeddedResult>,
    /// Training histories and times.
    pub training: TrainSummary,
    /// Ablation of the free-run measures.
    pub ablation: Vec<VariantResult>,
    /// Configuration used.
    pub config: Config,
    /// FOM wall time for the held-out case, when known (s).
    pub fom_seconds: Option<f64>,
    /// Wall time of the whole pipeline (s).
    pub pipeline_seconds: f64,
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

fn write_text(path: &Path, text: &str) -> Result<(), Error> {
    crate::checkpoint::write_atomic(path, text.as_bytes())
}

/// Trains, evaluates and reports; returns the metrics (also written to `out`).
pub fn run(cfg: &Config, ds: &Dataset, out: &Path, opts: &Options) -> Result<Metrics, Error> {
    let t0 = Instant::now();
    ds.validate()?;
    let test = &ds.test[0];
    // Before any training, so a too-short held-out case costs nothing.
    crate::metrics::check_windows(test, &cfg.eval)?;
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let ckpt_dir = out.join("checkpoints");
    let fitted = train::fit(
        cfg,
        &ds.train,
        &Checkpoints::In(ckpt_dir.clone()),
        opts.progress,
    )?;
    let rom = &fitted.rom;
    rom.save(&out.join(files::HOST))?;
    let (held_out, preds) = evaluate(rom, test, &cfg.eval);

    let mut embedded = Vec::new();
    let study = export::spec(rom).dims == rom_infer::Dims::STUDY;
    for (precision, name, file) in [
        (Precision::F32, "f32", files::F32),
        (Precision::Int8, "int8", files::INT8),
    ] {
        let bytes = export::encode(rom, precision)?;
        crate::checkpoint::write_atomic(&out.join(file), &bytes)?;
        if !study {
            // rom-infer's engine is compiled for the study's sizes only.
            continue;
        }
        let t = Stopwatch::start();
        let (x, _, _) = export::predict_embedded(&bytes, &test.loads)?;
        let (predict_seconds, predict_cpu_seconds) = t.elapsed();
        let max_abs = x
            .data()
            .iter()
            .zip(preds.rom.data())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        embedded.push(EmbeddedResult {
            precision: name.into(),
            bytes: bytes.len(),
            rom: crate::metrics::window_nmse(&cfg.eval, &test.response, &x, test.dt),
            max_abs_diff_vs_host_m: max_abs,
            predict_seconds,
            predict_cpu_seconds,
        });
    }

    let mut ablation = Vec::new();
    if opts.ablation {
        for v in ablation_variants(&cfg.lstm) {
            let path = ckpt_dir.join(format!("lstm-{}.ckpt.json", v.name));
            let (state, (secs, cpu)) = train::fit_lstm(
                &v.lstm,
                cfg.seed,
                &fitted.latent,
                Some(&path),
                &fitted.fingerprint,
                opts.progress,
                &v.name,
            )?;
            let vrom = train::assemble(
                &ds.train,
                rom.output.clone(),
                rom.autoencoder.clone(),
                &fitted.latent,
                state.best.clone(),
            );
            // Only the free-run NMSE: the autoencoder and its decoder bound are the main run's.
            let pred = vrom.predict(&test.loads);
            ablation.push(VariantResult {
                name: v.name,
                description: v.description,
                rom: crate::metrics::window_nmse(&cfg.eval, &test.response, &pred, test.dt),
                lstm_seconds: secs,
                lstm_cpu_seconds: cpu,
                best_epoch: state.best_epoch,
            });
        }
        ablation.push(VariantResult {
            name: "default".into(),
            description: format!(
                "this crate: noise {} + scheduled sampling to p = {} over {} epochs (rollouts \
                 restart from truth each window: {})",
                cfg.lstm.feedback_noise,
                cfg.lstm.rollout_probability,
                cfg.lstm.rollout_ramp_epochs,
                cfg.lstm.restart_from_truth
            ),
            rom: held_out.rom.clone(),
            lstm_seconds: fitted.summary.lstm_seconds,
            lstm_cpu_seconds: fitted.summary.lstm_cpu_seconds,
            best_epoch: fitted.summary.lstm_best_epoch,
        });
    }

    let plots = write_plots(cfg, rom, test, &preds, &fitted.summary, out);
    let metrics = Metrics {
        data_source: opts.data_source.clone(),
        train_cases: ds.train.iter().map(|c| c.name.clone()).collect(),
        held_out,
        embedded,
        training: fitted.summary,
        ablation,
        config: cfg.clone(),
        fom_seconds: opts.fom_seconds,
        pipeline_seconds: t0.elapsed().as_secs_f64(),
    };
    let json = serde_json::to_string_pretty(&metrics).map_err(|e| Error::Model(e.to_string()))?;
    write_text(&out.join(files::METRICS), &json)?;
    write_text(&out.join(files::REPORT), &markdown(&metrics, &plots))?;
    Ok(metrics)
}

/// Writes the figures; returns `(file, error)` per figure so a missing font or similar
/// leaves a note in the report instead of losing the run.
fn write_plots(
    cfg: &Config,
    rom: &Rom,
    test: &Case,
    preds: &crate::metrics::Predictions,
    summary: &TrainSummary,
    out: &Path,
) -> Vec<(String, Option<String>)> {
    let n = test.steps();
    let (s0, _) = window_steps(n, test.dt, cfg.eval.steady_from_s, f64::INFINITY);
    let s0 = s0.min(n.saturating_sub(2));
    let (_, s1) = window_steps(
        n,
        test.dt,
        0.0,
        cfg.eval.steady_from_s + cfg.eval.plot_window_s,
    );
    let steady_view = (s0, s1.max(s0 + 2).min(n));
    let (_, t1) = window_steps(n, test.dt, 0.0, cfg.eval.transient_to_s);
    let transient = (0, t1.max(2).min(n));
    let mut done = Vec::new();
    // (file, title, model output, legend, time-series window, spectrum window)
    type Figure<'a> = (
        &'a str,
        &'a str,
        &'a crate::tensor::Tensor,
        &'a str,
        (usize, usize),
        (usize, usize),
    );
    let figures: [Figure<'_>; 4] = [
        (
            "ae_steady.png",
            "True vs autoencoder, steady state",
            &preds.autoencoder,
            "autoencoder",
            steady_view,
            (s0, n),
        ),
        (
            "ae_transient.png",
            "True vs autoencoder, initial transient",
            &preds.autoencoder,
            "autoencoder",
            transient,
            transient,
        ),
        (
            "rom_steady.png",
            "True vs ROM (free run), steady state",
            &preds.rom,
            "ROM",
            steady_view,
            (s0, n),
        ),
        (
            "rom_transient.png",
            "True vs ROM (free run), initial transient",
            &preds.rom,
            "ROM",
            transient,
            transient,
        ),
    ];
    for (file, title, model, label, window, spectrum) in figures {
        let r = report::comparison_figure(
            &out.join(file),
            &format!("{title} — held-out case {}", test.name),
            &test.response,
            model,
            label,
            &rom.dof_names,
            test.dt,
            window,
            spectrum,
        );
        done.push((file.to_string(), r.err().map(|e| e.to_string())));
    }
    let r = report::loss_figure(
        &out.join("loss.png"),
        &summary.ae_history,
        &summary.lstm_history,
    );
    done.push(("loss.png".to_string(), r.err().map(|e| e.to_string())));
    done
}

/// A percentage with three decimals, or two significant digits below 0.01 %.
fn pct(v: f64) -> String {
    let decimals = if v.is_finite() && v > 0.0 && v < 0.01 {
        (1 - v.log10().floor() as i64) as usize
    } else {
        3
    };
    format!("{v:.decimals$} %")
}

/// The report's Markdown.
pub fn markdown(m: &Metrics, plots: &[(String, Option<String>)]) -> String {
    let h = &m.held_out;
    let mut s = String::new();
    let _ = writeln!(s, "# ssi-rom: AE + LSTM reduced-order model report\n");
    let _ = writeln!(
        s,
        "Data: {}. Trained on {} cases, tested on the held-out case `{}` ({:.0} s).\n",
        m.data_source,
        m.train_cases.len(),
        h.case,
        h.duration_s
    );
    let _ = writeln!(
        s,
        "## Fidelity on the held-out case (NMSE, mean over DOFs)\n"
    );
    let ev = &m.config.eval;
    let _ = writeln!(
        s,
        "| model | steady state (t ≥ {} s) | transient (t < {} s) | transient after the onset ({} ≤ t < {} s) |",
        ev.steady_from_s, ev.transient_to_s, ev.onset_s, ev.transient_to_s
    );
    let _ = writeln!(s, "|---|---|---|---|");
    let mut row = |name: &str, w: &WindowNmse| {
        let _ = writeln!(
            s,
            "| {name} | {} | {} | {} |",
            pct(w.steady.mean_percent),
            pct(w.transient.mean_percent),
            pct(w.after_onset.mean_percent)
        );
    };
    row(
        "decoder bound: best latent found per snapshot (a floor for any latent predictor)",
        &h.decoder_bound,
    );
    row(
        "autoencoder alone (the encoder's latent; the study's reference)",
        &h.autoencoder,
    );
    row("ROM, host f64 (free run)", &h.rom);
    for e in &m.embedded {
        row(
            &format!("ROM, rom-infer {} ({} B)", e.precision, e.bytes),
            &e.rom,
        );
    }
    let _ = writeln!(
        s,
        "\nStudy (Keras, its own data): 1.87 % steady state. Target here: ≤ 0.5 %.\n"
    );
    let _ = writeln!(s, "## Cost\n");
    let _ = writeln!(
        s,
        "Wall time on this (shared) machine, and the process's own on-CPU time, which other \
         users' load does not inflate.\n"
    );
    let _ = writeln!(s, "| stage | wall | on-CPU |");
    let _ = writeln!(s, "|---|---|---|");
    let t = &m.training;
    // (stage, wall, on-CPU, unit scale, unit)
    let mut rows = vec![
        (
            format!(
                "autoencoder training ({} epochs, best {})",
                t.ae_history.len(),
                t.ae_best_epoch + 1
            ),
            t.ae_seconds,
            t.ae_cpu_seconds,
            1.0,
            "s",
        ),
        (
            format!(
                "LSTM training ({} epochs, best {})",
                t.lstm_history.len(),
                t.lstm_best_epoch + 1
            ),
            t.lstm_seconds,
            t.lstm_cpu_seconds,
            1.0,
            "s",
        ),
        (
            format!("ROM prediction, host f64, {:.0} s", h.duration_s),
            h.predict_seconds,
            h.predict_cpu_seconds,
            1e3,
            "ms",
        ),
    ];
    rows.extend(m.embedded.iter().map(|e| {
        (
            format!(
                "ROM prediction, rom-infer {}, {:.0} s",
                e.precision, h.duration_s
            ),
            e.predict_seconds,
            e.predict_cpu_seconds,
            1e3,
            "ms",
        )
    }));
    for (stage, wall, cpu, scale, unit) in rows {
        let _ = writeln!(
            s,
            "| {stage} | {:.1} {unit} | {:.1} {unit} |",
            wall * scale,
            cpu * scale
        );
    }
    if let Some(f) = m.fom_seconds {
        let _ = writeln!(s, "| FOM (fom-sim), {:.0} s | {:.1} s | |", h.duration_s, f);
    }
    let _ = writeln!(s, "| whole pipeline | {:.1} s | |", m.pipeline_seconds);
    for e in &m.embedded {
        let _ = writeln!(
            s,
            "\nrom-infer {}: largest |embedded − host| = {:.3e} m.",
            e.precision, e.max_abs_diff_vs_host_m
        );
    }
    if !m.ablation.is_empty() {
        let _ = writeln!(
            s,
            "\n## Free-run measures (same autoencoder, same epochs)\n"
        );
        let _ = writeln!(
            s,
            "| LSTM training | steady NMSE | transient NMSE | after the onset | best epoch | wall | on-CPU |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        for v in &m.ablation {
            let _ = writeln!(
                s,
                "| {}: {} | {} | {} | {} | {} | {:.1} s | {:.1} s |",
                v.name,
                v.description,
                pct(v.rom.steady.mean_percent),
                pct(v.rom.transient.mean_percent),
                pct(v.rom.after_onset.mean_percent),
                v.best_epoch + 1,
                v.lstm_seconds,
                v.lstm_cpu_seconds
            );
        }
    }
    let _ = writeln!(s, "\n## Figures\n");
    for (file, err) in plots {
        match err {
            None => {
                let _ = writeln!(s, "![{file}]({file})\n");
            }
            Some(e) => {
                let _ = writeln!(s, "- `{file}` could not be drawn: {e}\n");
            }
        }
    }
    s
}

/// The one-paragraph headline printed at the end of the pipeline.
pub fn headline(m: &Metrics) -> String {
    let h = &m.held_out;
    let mut s = format!(
        "held-out `{}`: ROM NMSE steady {:.3} % (autoencoder alone {:.3} %, decoder bound {:.4} %), \
         transient {:.3} %; \
         training AE {:.1} s + LSTM {:.1} s wall ({:.1} s + {:.1} s on-CPU); \
         ROM prediction of {:.0} s: host {:.1} ms ({:.1} ms on-CPU)",
        h.case,
        h.rom.steady.mean_percent,
        h.autoencoder.steady.mean_percent,
        h.decoder_bound.steady.mean_percent,
        h.rom.transient.mean_percent,
        m.training.ae_seconds,
        m.training.lstm_seconds,
        m.training.ae_cpu_seconds,
        m.training.lstm_cpu_seconds,
        h.duration_s,
        h.predict_seconds * 1e3,
        h.predict_cpu_seconds * 1e3
    );
    for e in &m.embedded {
        let _ = write!(
            s,
            ", rom-infer {} {:.1} ms ({:.1} ms on-CPU, NMSE {:.3} %)",
            e.precision,
            e.predict_seconds * 1e3,
            e.predict_cpu_seconds * 1e3,
            e.rom.steady.mean_percent
        );
    }
    if let Some(f) = m.fom_seconds {
        let _ = write!(s, "; FOM {f:.1} s");
    }
    s
}

/// Where the pipeline's data come from.
#[derive(Clone, Debug)]
pub enum Source {
    /// Build (or resume, or reuse: fom-sim skips every case whose files are complete) a
    /// dataset with [`fom_sim::dataset::build`]; the pipeline's default is
    /// [`fom_sim::DatasetOptions::new`]`(OUT/dataset)`: the twelve presets, 500 s each, the
    /// default model, `prod-13` held out.
    Fom(Box<fom_sim::DatasetOptions>),
    /// An existing dataset directory (fom-sim's `manifest.json` layout), read as it is.
    Dir(PathBuf),
    /// The crate's synthetic modal system (development and CI; not the monopile).
    Synthetic(crate::synthetic::SyntheticSpec),
}

/// Builds the dataset of `opts` with fom-sim, reads it back with [`Dataset::read_dir`] and
/// times the FOM once more on the held-out case alone (wall s, for the ROM-vs-FOM headline;
/// the build itself runs cases in parallel and, when resuming, not at all).
pub fn build_fom(opts: &fom_sim::DatasetOptions) -> Result<(Dataset, f64), Error> {
    let report = fom_sim::dataset::build(opts)?;
    if report.manifest.is_none() {
        return Err(Error::Data(format!(
            "{}: the dataset is incomplete (a sharded build with other shards missing)",
            opts.out.display()
        )));
    }
    let ds = Dataset::read_dir(&opts.out)?;
    let loads = ds.test[0].load_history();
    let t = Stopwatch::start();
    fom_sim::simulate(&opts.model, &loads)?;
    let (fom_wall, _) = t.elapsed();
    Ok((ds, fom_wall))
}

/// Loads the dataset for `source` (`seed` drives the synthetic system only); returns it, a
/// description and, for a FOM dataset, the FOM's wall time on the held-out case.
pub fn load(source: &Source, seed: u64) -> Result<(Dataset, String, Option<f64>), Error> {
    match source {
        Source::Fom(opts) => {
            let (ds, fom_wall) = build_fom(opts)?;
            let names = |cases: &[Case]| {
                cases
                    .iter()
                    .map(|c| c.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let desc = format!(
                "fom-sim dataset in {}: {} load cases of {:.0} s at dt {} s, {} model; \
                 training {}; held out {}",
                opts.out.display(),
                ds.train.len() + ds.test.len(),
                ds.test[0].steps().saturating_sub(1) as f64 * ds.test[0].dt,
                ds.test[0].dt,
                if opts.model == fom_sim::Model::default() {
                    "default"
                } else {
                    "custom"
                },
                names(&ds.train),
                names(&ds.test)
            );
            Ok((ds, desc, Some(fom_wall)))
        }
        Source::Dir(dir) => Ok((
            Dataset::read_dir(dir)?,
            format!("dataset directory {}", dir.display()),
            None,
        )),
        Source::Synthetic(spec) => Ok((
            crate::synthetic::dataset(spec, seed),
            format!(
                "synthetic modal system ({} cases of {} s, {} nodes; not the monopile FOM)",
                spec.cases, spec.duration_s, spec.nodes
            ),
            None,
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autoencoder::AeConfig;
    use crate::synthetic::SyntheticSpec;
    use crate::tensor::Tensor;

    /// A dataset and configuration small enough for a test run of a few seconds.
    pub(crate) fn small() -> (Dataset, Config) {
        let spec = SyntheticSpec {
            nodes: 6,
            cases: 4,
            duration_s: 80.0,
            dt_s: 0.02,
        };
        small_with(spec, 12, 16)
    }

    /// [`small`] with the given data size and layer widths.
    pub(crate) fn small_with(
        spec: SyntheticSpec,
        ae_hidden: usize,
        lstm_hidden: usize,
    ) -> (Dataset, Config) {
        let cfg = Config {
            seed: 3,
            autoencoder: AeConfig {
                hidden: ae_hidden,
                epochs: 25,
                batch_size: 64,
                stride: 1,
                patience: 25,
                ..AeConfig::default()
            },
            lstm: LstmConfig {
                hidden: lstm_hidden,
                epochs: 12,
                window: 50,
                rollout_ramp_epochs: 4,
                ..LstmConfig::default()
            },
            eval: crate::config::EvalConfig {
                steady_from_s: 20.0,
                transient_to_s: 10.0,
                onset_s: 1.0,
                plot_window_s: 10.0,
            },
        };
        (crate::synthetic::dataset(&spec, 11), cfg)
    }

    /// Pipeline options for the tests: no ablation, no progress bars.
    fn quiet_options() -> Options {
        Options {
            ablation: false,
            progress: Progress::Hide,
            data_source: "test".into(),
            fom_seconds: None,
        }
    }

    #[test]
    fn end_to_end_on_a_synthetic_system() {
        // The study's sizes (31 nodes, 62-wide decoder, 45 cells) so that rom-infer's
        // compiled engine runs the exported files; short cases keep it to seconds.
        let spec = SyntheticSpec {
            nodes: 31,
            cases: 4,
            duration_s: 60.0,
            dt_s: 0.02,
        };
        let (ds, mut cfg) = small_with(spec, 62, 45);
        cfg.autoencoder.epochs = 80;
        cfg.lstm.epochs = 16;
        let dir = tempfile::tempdir().unwrap();
        let opts = quiet_options();
        let m = run(&cfg, &ds, dir.path(), &opts).unwrap();
        // Compared against the null model: predicting the mean scores 100 %. With 3 short
        // training cases and a few seconds of training the autoencoder gets to ~2 % and the
        // free-run ROM to a few percent (the full-size synthetic run reaches 0.003 % and
        // 0.15 %); the bounds leave room for seed-to-seed variation, not for a model that
        // learned nothing.
        let h = &m.held_out;
        assert!(
            h.autoencoder.steady.mean_percent < 5.0,
            "{:?}",
            h.autoencoder.steady.mean_percent
        );
        assert!(
            h.rom.steady.mean_percent < 15.0,
            "{:?}",
            h.rom.steady.mean_percent
        );
        // The decoder bound starts from both latents and only accepts improving steps; its
        // decoder loops sum in another order than the model's matrix products, hence the
        // rounding-level allowance (1e-9 relative, far below any real difference).
        for (b, ae, rom) in [
            (
                &h.decoder_bound.steady,
                &h.autoencoder.steady,
                &h.rom.steady,
            ),
            (
                &h.decoder_bound.transient,
                &h.autoencoder.transient,
                &h.rom.transient,
            ),
            (
                &h.decoder_bound.after_onset,
                &h.autoencoder.after_onset,
                &h.rom.after_onset,
            ),
        ] {
            assert!(
                b.mean_percent <= ae.mean_percent.min(rom.mean_percent) * (1.0 + 1e-9),
                "{b:?}"
            );
        }
        // rom-infer runs the exported f32 file to f32 round-off of the host model.
        let f32_run = &m.embedded[0];
        let scale = ds.test[0]
            .response
            .data()
            .iter()
            .fold(0.0f64, |a, b| a.max(b.abs()));
        assert!(
            f32_run.max_abs_diff_vs_host_m < 1e-3 * scale,
            "{}",
            f32_run.max_abs_diff_vs_host_m
        );
        for f in [
            files::HOST,
            files::F32,
            files::INT8,
            files::METRICS,
            files::REPORT,
        ] {
            assert!(dir.path().join(f).exists(), "{f}");
        }
        // The host model file reloads to the same predictions.
        let rom = Rom::load(&dir.path().join(files::HOST)).unwrap();
        let (again, _) = evaluate(&rom, &ds.test[0], &cfg.eval);
        assert_eq!(again.rom, h.rom);
    }

    #[test]
    fn checkpoints_resume_and_refuse_other_runs() {
        // Epoch-level resume is checked in autoencoder::tests and sequence::tests; here the
        // run level: a finished run's checkpoints reload to the same model (training is
        // skipped), and checkpoints of another configuration are refused.
        let (ds, mut cfg) = small();
        cfg.autoencoder.epochs = 4;
        cfg.lstm.epochs = 2;
        let full = train::fit(&cfg, &ds.train, &Checkpoints::Off, Progress::Hide).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let ckpt = Checkpoints::In(dir.path().to_path_buf());
        let first = train::fit(&cfg, &ds.train, &ckpt, Progress::Hide).unwrap();
        let again = train::fit(&cfg, &ds.train, &ckpt, Progress::Hide).unwrap();
        assert_eq!(first.rom, full.rom);
        assert_eq!(again.rom, full.rom);
        let mut other = cfg.clone();
        other.autoencoder.lr *= 2.0;
        let err = train::fit(&other, &ds.train, &ckpt, Progress::Hide).unwrap_err();
        assert!(err.to_string().contains("another configuration"), "{err}");
    }

    #[test]
    fn a_diverging_training_stops_and_keeps_the_last_good_checkpoint() {
        let (ds, cfg) = small();
        let x = ds.train[0].response.clone();
        let x = crate::scaling::Scaling::fit(&[&x]).normalise(&x);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ae.ckpt.json");
        let ae = AeConfig {
            epochs: 2,
            ..cfg.autoencoder.clone()
        };
        let mut state = crate::autoencoder::AeState::new(&ae, x.rows(), 1);
        let mut save = |s: &crate::autoencoder::AeState| crate::checkpoint::save(&path, "fp", s);
        crate::autoencoder::train(&ae, 1, &x, &mut state, &mut save).unwrap();
        let good = state.clone();
        // An absurd step size: the weights overflow within two batches.
        let bad = AeConfig {
            epochs: 4,
            lr: 1e200,
            ..ae.clone()
        };
        state.done = false;
        let err = crate::autoencoder::train(&bad, 1, &x, &mut state, &mut save).unwrap_err();
        assert!(matches!(err, Error::Diverged(_)), "{err}");
        assert!(
            err.to_string().contains("last good state is epoch 2"),
            "{err}"
        );
        let kept: crate::autoencoder::AeState =
            crate::checkpoint::load(&path, "fp").unwrap().unwrap();
        assert_eq!(kept, good);
        // The in-memory state is left at the last good epoch too.
        assert_eq!(
            (&state.model, &state.adam, state.epoch),
            (&good.model, &good.adam, good.epoch)
        );
    }

    #[test]
    fn bad_datasets_are_rejected_with_the_reason() {
        let (ds, cfg) = small();
        let mut nan = ds.clone();
        nan.train[1].response.set(3, 17, f64::NAN);
        let e = train::fit(&cfg, &nan.train, &Checkpoints::Off, Progress::Hide).unwrap_err();
        assert!(
            e.to_string()
                .contains("non-finite value in response at step 17"),
            "{e}"
        );

        let mut short = ds.clone();
        let c = &mut short.train[0];
        c.response = Tensor::from_fn(c.response.rows(), 10, |i, j| c.response.get(i, j));
        let e = short.validate().unwrap_err();
        assert!(
            e.to_string().contains("load steps but 10 response steps"),
            "{e}"
        );

        let mut chans = ds.clone();
        chans.train[2].loads = Tensor::zeros(3, chans.train[2].steps());
        let e = chans.validate().unwrap_err();
        assert!(
            e.to_string().contains("3 forcing channels, expected 4"),
            "{e}"
        );

        let mut empty = ds.clone();
        let c = &mut empty.train[0];
        c.loads = Tensor::zeros(4, 0);
        c.response = Tensor::zeros(c.response.rows(), 0);
        let e = empty.validate().unwrap_err();
        assert!(e.to_string().contains("empty case"), "{e}");

        let mut dofs = ds.clone();
        dofs.test[0].response = Tensor::zeros(4, dofs.test[0].steps());
        dofs.test[0].dof_names = fom_sim::displacement_columns(2);
        let e = dofs.validate().unwrap_err();
        assert!(e.to_string().contains("has 4 DOFs"), "{e}");

        let none = Dataset {
            train: vec![],
            test: ds.test.clone(),
        };
        assert!(none
            .validate()
            .unwrap_err()
            .to_string()
            .contains("no training cases"));

        // A held-out case too short for the steady-state window is refused before training,
        // and nothing is written.
        let mut brief = cfg.clone();
        let duration = (ds.test[0].steps() - 1) as f64 * ds.test[0].dt;
        brief.eval.steady_from_s = duration;
        let dir = tempfile::tempdir().unwrap();
        let opts = quiet_options();
        let out = dir.path().join("out");
        let e = run(&brief, &ds, &out, &opts).unwrap_err();
        assert!(e.to_string().contains("eval.steady_from_s"), "{e}");
        assert!(!out.exists());
    }

    #[test]
    fn a_dataset_directory_round_trips_and_checksums_are_verified() {
        let (ds, _) = small();
        let dir = tempfile::tempdir().unwrap();
        ds.write_dir(dir.path()).unwrap();
        let back = Dataset::read_dir(dir.path()).unwrap();
        assert_eq!(back.train.len(), ds.train.len());
        assert_eq!(back.test[0].name, ds.test[0].name);
        // CSV round trip of displacements is exact to printing precision (shortest repr).
        assert_eq!(back.test[0].response, ds.test[0].response);
        // Tamper with one file: the checksum catches it.
        let p = dir.path().join(&ds.train[0].name).join("loads.csv");
        let mut text = std::fs::read_to_string(&p).unwrap();
        let last = text.lines().last().unwrap().to_string();
        text.push_str(&last);
        std::fs::write(&p, text).unwrap();
        let e = Dataset::read_dir(dir.path()).unwrap_err();
        assert!(e.to_string().contains("SHA-256"), "{e}");
    }

    #[test]
    fn the_fom_dataset_is_fom_sims_presets_read_back_exactly() {
        // fom-sim's builder with its real solver on the twelve presets, shortened to 20 s
        // (1001 samples each) so the test takes seconds.
        let root = tempfile::tempdir().unwrap();
        let mut opts = fom_sim::DatasetOptions {
            jobs: Some(2),
            progress: fom_sim::dataset::Progress::Hidden,
            ..fom_sim::DatasetOptions::new(root.path().join("dataset"))
        };
        for c in &mut opts.cases.cases {
            c.params.duration = 20.0;
        }
        let (ds, desc, fom_wall) = load(&Source::Fom(Box::new(opts.clone())), 0).unwrap();
        assert!(fom_wall.is_some_and(|t| t > 0.0), "{fom_wall:?}");
        assert!(desc.contains("12 load cases of 20 s"), "{desc}");
        let presets = fom_sim::loads::presets();
        let train: Vec<&str> = ds.train.iter().map(|c| c.name.as_str()).collect();
        let expect: Vec<&str> = presets
            .cases
            .iter()
            .filter(|c| !c.held_out)
            .map(|c| c.name.as_str())
            .collect();
        assert_eq!(train, expect);
        assert_eq!(ds.test.len(), 1);
        assert_eq!(ds.test[0].name, "prod-13");

        // Against fom-sim's plain reader (no checks, no conversion): the same numbers.
        let dir = &opts.out.clone();
        let theirs = fom_sim::Manifest::read(&dir.join("manifest.json")).unwrap();
        assert_eq!(theirs.cases.len(), 12);
        for entry in &theirs.cases {
            assert_eq!(entry.held_out, entry.name == "prod-13");
            let (l, r) = entry.read(dir).unwrap();
            let direct = Case::from_fom(&entry.name, &l, &r).unwrap();
            let ours = ds
                .train
                .iter()
                .chain(&ds.test)
                .find(|c| c.name == entry.name)
                .unwrap();
            assert_eq!(ours, &direct);
            assert_eq!((ours.steps(), ours.response.rows()), (1001, 62));
        }
        let text = std::fs::read_to_string(dir.join("manifest.json")).unwrap();

        // A second build reuses every case (the files are not rewritten; the solver is
        // deterministic, so only their modification time would tell).
        let stamp = || {
            std::fs::metadata(dir.join("prod-05/response.csv"))
                .and_then(|m| m.modified())
                .unwrap()
        };
        let before = stamp();
        let (again, _, _) = load(&Source::Fom(Box::new(opts)), 0).unwrap();
        assert_eq!(stamp(), before);
        assert_eq!(again.test[0], ds.test[0]);

        // A field the format does not have is refused, naming it.
        let bad = text.replacen("\"format\"", "\"extra\": 1, \"format\"", 1);
        std::fs::write(dir.join("manifest.json"), bad).unwrap();
        let e = Dataset::read_dir(dir).unwrap_err();
        assert!(e.to_string().contains("unknown field `extra`"), "{e}");
    }

    #[test]
    fn percentages_keep_two_significant_digits_when_small() {
        assert_eq!(pct(0.129), "0.129 %");
        assert_eq!(pct(18.4931), "18.493 %");
        assert_eq!(pct(0.0005), "0.00050 %");
        assert_eq!(pct(0.0042), "0.0042 %");
        assert_eq!(pct(0.0), "0.000 %");
        assert_eq!(pct(f64::NAN), "NaN %");
    }
}
