//! `rom-train`: trains, evaluates and exports the monopile's AE + LSTM reduced-order model.
//!
//! A thin layer over the library: argument parsing, file formats at the edges, one error
//! message with its context and exit code 1 on failure.
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context};
use clap::{Parser, Subcommand, ValueEnum};
use rom_infer::Precision;
use rom_train::data::to_response;
use rom_train::pipeline::{self, files, Source};
use rom_train::synthetic::SyntheticSpec;
use rom_train::tensor::Tensor;
use rom_train::train::{Checkpoints, Progress};
use rom_train::{export, Config, Rom};

/// Autoencoder + LSTM reduced-order model of a monopile in nonlinear soil.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// No progress bars.
    #[arg(long, global = true)]
    quiet: bool,
}

/// Which engine runs a prediction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Engine {
    /// rom-train's f64 host model (needs `model-host.json`).
    Host,
    /// rom-infer's f32/int8 engine (a `.rom` file, or a host model exported to f32 on the fly).
    Embedded,
}

#[derive(Subcommand)]
enum Command {
    /// The main job: dataset → train → test on the held-out case → report + model files.
    Pipeline {
        /// Output directory (report, model files, checkpoints; an interrupted run resumes).
        #[arg(long)]
        out: PathBuf,
        /// Existing dataset directory (fom-sim layout with manifest.json), read as it is.
        /// Default: build fom-sim's 12 preset cases (default model) into OUT/dataset; cases
        /// already complete there are reused, an interrupted build resumes.
        #[arg(long, conflicts_with = "synthetic")]
        data: Option<PathBuf>,
        /// Threads for building the FOM dataset (default: one per core).
        #[arg(long, conflicts_with_all = ["data", "synthetic"])]
        jobs: Option<usize>,
        /// Use the synthetic modal system instead of FOM data (development, CI).
        #[arg(long)]
        synthetic: bool,
        /// Synthetic case duration (s).
        #[arg(long, default_value_t = 500.0)]
        synthetic_duration: f64,
        /// TOML configuration (defaults when omitted; see `rom-train config`).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Skip the ablation of the free-run measures (saves three LSTM trainings).
        #[arg(long)]
        no_ablation: bool,
    },
    /// Train on a dataset directory and write the model files (no report).
    Train {
        /// Dataset directory (manifest.json); held-out cases are not used.
        #[arg(long)]
        data: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// TOML configuration.
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// Predict displacements for a load history (fom-sim loads CSV → response CSV).
    Predict {
        /// Model: `model-host.json` or a rom-infer `.rom` file.
        #[arg(long)]
        model: PathBuf,
        /// Loads CSV (`time,fx,fy,mx,my`, SI, uniform dt equal to the model's unless
        /// `--resample`).
        #[arg(long)]
        loads: PathBuf,
        /// Output: CSV (`time,x1,..,y31`, m) or, for a path ending in `.npy`, fom-sim's NumPy
        /// layout (float64, shape `(steps, 1 + DOFs)`, time first).
        #[arg(long)]
        out: PathBuf,
        /// Engine (default: host for a host model, embedded for a `.rom` file).
        #[arg(long, value_enum)]
        engine: Option<Engine>,
        /// Interpolate the loads linearly onto the model's dt first (from their first sample
        /// time; e.g. OpenFAST output at another step). Without it they must be at the model's
        /// dt already.
        #[arg(long)]
        resample: bool,
    },
    /// Score a trained model on the cases of a dataset directory: NMSE of the free-running
    /// ROM, the autoencoder alone and the decoder bound, steady state, transient and after
    /// the onset.
    Evaluate {
        /// Host model (`model-host.json`).
        #[arg(long)]
        model: PathBuf,
        /// Dataset directory (fom-sim layout with manifest.json).
        #[arg(long)]
        data: PathBuf,
        /// Score every case, training cases included (default: the held-out cases).
        #[arg(long, conflicts_with = "case")]
        all: bool,
        /// Score only this case (repeatable).
        #[arg(long)]
        case: Vec<String>,
        /// TOML configuration whose `[eval]` windows are used (defaults when omitted).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Also write the full results (per-DOF NMSE included) to this JSON file.
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// Write a synthetic dataset directory (manifest layout) for tests and demos.
    SynthDataset {
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Case duration (s).
        #[arg(long, default_value_t = 500.0)]
        duration: f64,
        /// Number of cases (the last is held out).
        #[arg(long, default_value_t = 12)]
        cases: usize,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Time ROM predictions of a 500 s operational load history (host f64 and rom-infer).
    Bench {
        /// Host model (`model-host.json`).
        #[arg(long)]
        model: PathBuf,
        /// Repetitions; the fastest on-CPU time is reported.
        #[arg(long, default_value_t = 5)]
        repeat: usize,
    },
    /// Print the default configuration as TOML.
    Config,
}

fn main() -> std::process::ExitCode {
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn config(path: Option<&Path>) -> anyhow::Result<Config> {
    Ok(match path {
        Some(p) => Config::read(p)?,
        None => Config::default(),
    })
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let progress = if cli.quiet {
        Progress::Hide
    } else {
        Progress::Show
    };
    match cli.command {
        Command::Pipeline {
            out,
            data,
            jobs,
            synthetic,
            synthetic_duration,
            config: cfg_path,
            no_ablation,
        } => {
            let cfg = config(cfg_path.as_deref())?;
            let source = match (data, synthetic) {
                (Some(dir), _) => Source::Dir(dir),
                (None, true) => Source::Synthetic(SyntheticSpec {
                    duration_s: synthetic_duration,
                    ..SyntheticSpec::default()
                }),
                (None, false) => Source::Fom(Box::new(fom_sim::DatasetOptions {
                    jobs,
                    progress: if cli.quiet {
                        fom_sim::dataset::Progress::Hidden
                    } else {
                        fom_sim::dataset::Progress::Bar
                    },
                    ..fom_sim::DatasetOptions::new(out.join("dataset"))
                })),
            };
            let (ds, desc, fom_seconds) =
                pipeline::load(&source, cfg.seed).context("building or loading the dataset")?;
            let opts = pipeline::Options {
                ablation: !no_ablation,
                progress,
                data_source: desc,
                fom_seconds,
            };
            let m = pipeline::run(&cfg, &ds, &out, &opts).context("pipeline")?;
            println!("{}", pipeline::headline(&m));
            println!("report: {}", out.join(files::REPORT).display());
        }
        Command::Train {
            data,
            out,
            config: cfg_path,
        } => {
            let cfg = config(cfg_path.as_deref())?;
            let ds = rom_train::data::Dataset::read_dir(&data)
                .with_context(|| format!("reading dataset {}", data.display()))?;
            let fitted = rom_train::train::fit(
                &cfg,
                &ds.train,
                &Checkpoints::In(out.join("checkpoints")),
                progress,
            )
            .context("training")?;
            fitted.rom.save(&out.join(files::HOST))?;
            export::write(&fitted.rom, Precision::F32, &out.join(files::F32))?;
            export::write(&fitted.rom, Precision::Int8, &out.join(files::INT8))?;
            println!(
                "trained: autoencoder {:.1} s, LSTM {:.1} s; models in {}",
                fitted.summary.ae_seconds,
                fitted.summary.lstm_seconds,
                out.display()
            );
        }
        Command::Predict {
            model,
            loads,
            out,
            engine,
            resample,
        } => predict(&model, &loads, &out, engine, resample)?,
        Command::Evaluate {
            model,
            data,
            all,
            case,
            config: cfg_path,
            json,
        } => {
            let cfg = config(cfg_path.as_deref())?;
            let rom = Rom::load(&model)?;
            let ds = rom_train::data::Dataset::read_dir(&data)
                .with_context(|| format!("reading dataset {}", data.display()))?;
            let every: Vec<&rom_train::Case> = ds.train.iter().chain(&ds.test).collect();
            let cases: Vec<&rom_train::Case> = if all {
                every
            } else if case.is_empty() {
                ds.test.iter().collect()
            } else {
                case.iter()
                    .map(|name| {
                        every
                            .iter()
                            .copied()
                            .find(|c| &c.name == name)
                            .with_context(|| {
                                let names: Vec<&str> =
                                    every.iter().map(|c| c.name.as_str()).collect();
                                format!(
                                    "{}: no case `{name}` (cases: {})",
                                    data.display(),
                                    names.join(", ")
                                )
                            })
                    })
                    .collect::<anyhow::Result<_>>()?
            };
            let evals = rom_train::metrics::evaluate_cases(&rom, &cases, &cfg.eval)
                .with_context(|| format!("evaluating {}", model.display()))?;
            print!("{}", rom_train::metrics::table(&evals, &cfg.eval));
            if let Some(path) = json {
                let text = serde_json::to_string_pretty(&evals)?;
                rom_train::checkpoint::write_atomic(&path, text.as_bytes())?;
                println!("results: {}", path.display());
            }
        }
        Command::SynthDataset {
            out,
            duration,
            cases,
            seed,
        } => {
            if cases < 2 {
                bail!("--cases must be at least 2 (one is held out)");
            }
            let spec = SyntheticSpec {
                duration_s: duration,
                cases,
                ..SyntheticSpec::default()
            };
            rom_train::synthetic::dataset(&spec, seed).write_dir(&out)?;
            println!("wrote {}", out.join("manifest.json").display());
        }
        Command::Bench { model, repeat } => bench(&model, repeat.max(1))?,
        Command::Config => print!("{}", Config::default().to_toml()),
    }
    Ok(())
}

fn bench(model: &Path, repeat: usize) -> anyhow::Result<()> {
    let rom = Rom::load(model)?;
    let loads = fom_sim::loads::operational_loads(500.0, rom.dt_s, 7);
    let ch = loads.channels();
    let u = Tensor::from_fn(4, loads.len(), |i, j| ch[i][j]);
    let f32_file = export::encode(&rom, Precision::F32)?;
    let int8_file = export::encode(&rom, Precision::Int8)?;
    type Run<'a> = Box<dyn Fn() -> anyhow::Result<()> + 'a>;
    let runs: [(&str, Run<'_>); 4] = [
        (
            "host f64",
            Box::new(|| {
                std::hint::black_box(rom.predict(&u));
                Ok(())
            }),
        ),
        (
            "rom-infer f32",
            Box::new(|| {
                std::hint::black_box(export::predict_embedded(&f32_file, &u)?);
                Ok(())
            }),
        ),
        (
            // The same steps without building the output: what the output costs.
            "rom-infer f32, steps only",
            Box::new(|| {
                let model = rom_infer::StudyModel::from_bytes(&f32_file)
                    .map_err(|e| anyhow::anyhow!("{e}"))?;
                let mut state = model.new_state();
                for k in 0..u.cols() {
                    let c = u.col(k);
                    let f = [c[0] as f32, c[1] as f32, c[2] as f32, c[3] as f32];
                    std::hint::black_box(model.step(&mut state, &f));
                }
                Ok(())
            }),
        ),
        (
            "rom-infer int8",
            Box::new(|| {
                std::hint::black_box(export::predict_embedded(&int8_file, &u)?);
                Ok(())
            }),
        ),
    ];
    println!(
        "ROM prediction of {} steps (500 s), best of {repeat}:",
        u.cols()
    );
    for (name, run) in runs {
        let (mut best_wall, mut best_cpu) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..repeat {
            let sw = rom_train::cpu::Stopwatch::start();
            run()?;
            let (w, c) = sw.elapsed();
            best_wall = best_wall.min(w);
            best_cpu = best_cpu.min(c);
        }
        println!(
            "  {name:<26} {:7.1} ms on-CPU, {:7.1} ms wall",
            best_cpu * 1e3,
            best_wall * 1e3
        );
    }
    Ok(())
}

fn predict(
    model: &Path,
    loads: &Path,
    out: &Path,
    engine: Option<Engine>,
    resample: bool,
) -> anyhow::Result<()> {
    let bytes = std::fs::read(model).with_context(|| format!("reading {}", model.display()))?;
    let is_host = bytes.first() == Some(&b'{');
    let engine = engine.unwrap_or(if is_host {
        Engine::Host
    } else {
        Engine::Embedded
    });
    // The model first: its sample period decides whether the loads fit (or how to resample).
    let (host, file) = match engine {
        Engine::Host => {
            if !is_host {
                bail!("--engine host needs the host model (model-host.json), not a .rom file");
            }
            (Some(Rom::load(model)?), Vec::new())
        }
        Engine::Embedded if is_host => (None, export::encode(&Rom::load(model)?, Precision::F32)?),
        Engine::Embedded => (None, bytes),
    };
    let model_dt = match &host {
        Some(rom) => rom.dt_s,
        None => f64::from(
            export::spec_dt(&file).map_err(|e| anyhow::anyhow!("{}: {e}", model.display()))?,
        ),
    };
    let mut history = fom_sim::LoadHistory::read_csv(loads)
        .with_context(|| format!("reading loads {}", loads.display()))?;
    if resample {
        // Onto t0, t0 + dt, … from the history's own first sample time.
        let t0 = history.time[0];
        history.time.iter_mut().for_each(|t| *t -= t0);
        history = history
            .resample(model_dt)
            .with_context(|| format!("resampling {}", loads.display()))?;
        history.time.iter_mut().for_each(|t| *t += t0);
    }
    let n = history.len();
    if n < 2 {
        bail!("{}: {n} load sample(s), need at least 2", loads.display());
    }
    let dt = (history.time[n - 1] - history.time[0]) / (n - 1) as f64;
    for (k, w) in history.time.windows(2).enumerate() {
        if ((w[1] - w[0]) - model_dt).abs() > 1e-6 * model_dt {
            bail!(
                "{}: step {} → {} is {} s, the model runs at dt = {} s; pass --resample to \
                 interpolate the loads onto the model's dt",
                loads.display(),
                k,
                k + 1,
                w[1] - w[0],
                model_dt
            );
        }
    }
    let ch = history.channels();
    let u = Tensor::from_fn(4, n, |i, j| ch[i][j]);
    let t = Instant::now();
    let (x, names) = match &host {
        Some(rom) => (rom.predict(&u), rom.dof_names.clone()),
        None => {
            let (x, names, _) = export::predict_embedded(&file, &u)?;
            let (_, precision) = rom_infer::decode(&file)
                .map_err(|e| anyhow::anyhow!("{}: {e}", model.display()))?;
            eprintln!("rom-infer model, {precision:?} weights");
            (x, names)
        }
    };
    let secs = t.elapsed().as_secs_f64();
    let mut resp = to_response(&x, &names, model_dt);
    resp.time.clone_from(&history.time);
    resp.write(out)
        .with_context(|| format!("writing {}", out.display()))?;
    eprintln!(
        "predicted {} steps ({:.0} s) with the {:?} engine in {:.1} ms",
        n,
        (n - 1) as f64 * dt,
        engine,
        secs * 1e3
    );
    Ok(())
}
