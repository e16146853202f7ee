//! `rom-train predict`: displacements for a load history, with the host model or rom-infer's
//! engine, written in fom-sim's response format at the input's own sample times.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context};
use clap::ValueEnum;
use rom_infer::Precision;
use rom_train::data::case::{loads_tensor, off_grid, to_response, GRID_TOLERANCE};
use rom_train::export::{self, precision_name, Embedded};
use rom_train::{Predictor, Rom};

/// Which engine runs a prediction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Engine {
    /// rom-train's f64 host model (needs `model-host.json`).
    Host,
    /// rom-infer's engine (a `.rom` file as it is, or a host model exported on the fly at
    /// `--precision`).
    Embedded,
}

/// Arguments of `rom-train predict`.
#[derive(clap::Args)]
pub struct Args {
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
    /// Precision of the file the embedded engine runs when `--model` is a host model
    /// (default f32). A `.rom` file runs at its own precision; naming another is an error.
    #[arg(long, value_enum)]
    precision: Option<super::PrecisionArg>,
}

/// The model, parsed once: the engine that predicts, its time step and its DOF names.
struct Model<'a> {
    predictor: Box<dyn Predictor + 'a>,
    dt_s: f64,
    dof_names: Vec<String>,
}

/// Reads the model file once, then the loads; predicts; writes the response.
pub fn run(args: Args) -> anyhow::Result<()> {
    let path = &args.model;
    if let (Ok(out), Ok(model)) = (
        std::fs::canonicalize(&args.out),
        std::fs::canonicalize(path),
    ) {
        if out == model {
            bail!(
                "--out {} is the model file: writing it would destroy the model",
                args.out.display()
            );
        }
    }
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let is_host = bytes.first() == Some(&b'{');
    let engine = args.engine.unwrap_or(if is_host {
        Engine::Host
    } else {
        Engine::Embedded
    });
    if engine == Engine::Host && !is_host {
        bail!("--engine host needs the host model (model-host.json), not a .rom file");
    }
    let host = if is_host {
        Some(Rom::from_json(&bytes, path)?)
    } else {
        None
    };
    let precision = args.precision.map(Precision::from);
    if engine == Engine::Host && precision.is_some() {
        bail!("--precision is for the embedded engine; the host engine runs the model in f64");
    }
    // The embedded engine runs the `.rom` file as it is, or the host model exported at the
    // chosen precision.
    let file = match (&host, engine) {
        (Some(rom), Engine::Embedded) => export::encode(rom, precision.unwrap_or(Precision::F32))?,
        _ => bytes,
    };
    let model = match (host, engine) {
        (Some(rom), Engine::Host) => Model {
            dt_s: rom.dt_s,
            dof_names: rom.dof_names.clone(),
            predictor: Box::new(rom),
        },
        _ => {
            let e = Embedded::parse(&file).with_context(|| path.display().to_string())?;
            if let Some(p) = precision.filter(|p| *p != e.precision()) {
                bail!(
                    "{}: the file holds {} weights, --precision asks for {}; export the host \
                     model instead, or drop --precision",
                    path.display(),
                    precision_name(e.precision()),
                    precision_name(p)
                );
            }
            eprintln!("rom-infer model, {} weights", precision_name(e.precision()));
            Model {
                dt_s: e.dt_s(),
                dof_names: e.dof_names(),
                predictor: Box::new(e),
            }
        }
    };
    // The model first: its sample period decides whether the loads fit (or how to resample).
    let dt = model.dt_s;
    let history = read_loads(&args.loads, dt, args.resample)?;
    let n = history.len();
    let t = Instant::now();
    let x = model.predictor.predict(&loads_tensor(&history))?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    to_response(&x, &model.dof_names, &history.time)
        .write(&args.out)
        .with_context(|| format!("writing {}", args.out.display()))?;
    eprintln!(
        "predicted {n} steps ({:.0} s) with the {engine:?} engine in {ms:.1} ms",
        history.time[n - 1] - history.time[0]
    );
    Ok(())
}

/// The loads of `path` at the model's step `dt`: resampled onto `t0 + k·dt` from their first
/// sample time `t0` with `resample`; otherwise they must be uniformly sampled (every sample
/// on the grid of their own mean interval) at an interval equal to `dt`, both within
/// [`GRID_TOLERANCE`] of the step. (A `.rom` file stores `dt` in f32, so the check compares
/// intervals rather than accumulating `dt` over the history.)
fn read_loads(path: &Path, dt: f64, resample: bool) -> anyhow::Result<fom_sim::LoadHistory> {
    let mut history = fom_sim::LoadHistory::read_csv(path)
        .with_context(|| format!("reading loads {}", path.display()))?;
    if resample {
        let t0 = history.time[0];
        history.time.iter_mut().for_each(|t| *t -= t0);
        history = history
            .resample(dt)
            .with_context(|| format!("resampling {}", path.display()))?;
        history.time.iter_mut().for_each(|t| *t += t0);
    }
    let n = history.len();
    if n < 2 {
        bail!("{}: {n} load sample(s), need at least 2", path.display());
    }
    let own = (history.time[n - 1] - history.time[0]) / (n - 1) as f64;
    if let Some((k, t)) = off_grid(&history.time, own) {
        bail!(
            "{}: sample {k} at t = {t} s breaks the uniform step of {own} s; pass --resample \
             to interpolate the loads onto the model's dt = {dt} s",
            path.display()
        );
    }
    if (own - dt).abs() > GRID_TOLERANCE * dt {
        bail!(
            "{}: the loads are sampled every {own} s, the model runs at dt = {dt} s; pass \
             --resample to interpolate the loads onto the model's dt",
            path.display()
        );
    }
    Ok(history)
}
