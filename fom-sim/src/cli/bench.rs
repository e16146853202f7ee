//! `fom-sim bench`: the benchmark run without criterion, for quick measurements on any
//! machine (the criterion bench in `benches/simulate.rs` runs the same case).

use std::path::PathBuf;
use std::time::Instant;

use fom_sim::loads::operational_loads;
use fom_sim::{simulate_with, Options};

/// Arguments of `fom-sim bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file (TOML); the default model if omitted.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Override the number of elements.
    #[arg(long)]
    elements: Option<usize>,
    /// Simulated duration (s).
    #[arg(long, default_value_t = 500.0)]
    duration: f64,
    /// Seed of the synthetic operational load history.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Timed repetitions (the median is reported).
    #[arg(long, default_value_t = 11)]
    repeat: usize,
    /// Also write the load history used (CSV) here.
    #[arg(long)]
    write_loads: Option<PathBuf>,
}

/// Runs the benchmark and prints median and minimum wall-clock time.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut model = super::load_model(args.model.as_deref())?;
    if let Some(e) = args.elements {
        model.pile.elements = e;
    }
    let loads = operational_loads(args.duration, model.solver.dt, args.seed);
    if let Some(p) = &args.write_loads {
        loads.write_csv(p)?;
    }
    let mut times = Vec::with_capacity(args.repeat);
    let mut cpu = Vec::with_capacity(args.repeat);
    let mut stats = None;
    for _ in 0..args.repeat.max(1) {
        let (start, cpu_start) = (Instant::now(), thread_cpu_seconds());
        let (r, s) = simulate_with(&model, &loads, &Options::default(), &mut |_| {})?;
        times.push(start.elapsed().as_secs_f64());
        if let (Some(a), Some(b)) = (cpu_start, thread_cpu_seconds()) {
            cpu.push(b - a);
        }
        std::hint::black_box(r);
        stats = Some(s);
    }
    times.sort_by(f64::total_cmp);
    cpu.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    if !cpu.is_empty() {
        println!(
            "on-CPU time of the solver thread: median {:.4} s, min {:.4} s (excludes time waiting for a core)",
            cpu[cpu.len() / 2],
            cpu[0]
        );
    }
    if let Some(s) = stats {
        println!(
            "elements {} duration {} s dt {} s: median {:.4} s, min {:.4} s over {} runs; {} steps, {:.3} Newton iterations/step, {} factorisations, {} cut-backs",
            model.pile.elements,
            args.duration,
            model.solver.dt,
            median,
            times[0],
            times.len(),
            s.steps,
            s.iterations as f64 / s.steps.max(1) as f64,
            s.factorizations,
            s.cutbacks
        );
    }
    Ok(())
}

/// Time this thread has spent on a CPU (s), from Linux's `/proc/thread-self/schedstat`; on a
/// machine shared with other jobs it is a steadier figure than wall-clock time.
fn thread_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}
