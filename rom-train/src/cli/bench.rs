//! `rom-train bench`: time ROM predictions of a 500 s operational load history with the host
//! f64 model and rom-infer's engine (f32 and int8), best of several repetitions.

use std::path::PathBuf;

use rom_infer::Precision;
use rom_train::data::case::loads_tensor;
use rom_train::export::{self, Embedded};
use rom_train::timing::Stopwatch;
use rom_train::Rom;

/// Arguments of `rom-train bench`.
#[derive(clap::Args)]
pub struct Args {
    /// Host model (`model-host.json`).
    #[arg(long)]
    model: PathBuf,
    /// Repetitions; the fastest on-CPU time is reported.
    #[arg(long, default_value_t = 5)]
    repeat: usize,
}

/// Prints the fastest wall and on-CPU time of each engine.
pub fn run(args: Args) -> anyhow::Result<()> {
    let repeat = args.repeat.max(1);
    let rom = Rom::load(&args.model)?;
    let loads = loads_tensor(&fom_sim::loads::operational_loads(500.0, rom.dt_s, 7));
    let f32_file = export::encode(&rom, Precision::F32)?;
    let int8_file = export::encode(&rom, Precision::Int8)?;
    let (f32_model, int8_model) = (Embedded::parse(&f32_file)?, Embedded::parse(&int8_file)?);
    let steps_only = rom_infer::StudyModel::from_bytes(&f32_file)
        .map_err(|e| anyhow::anyhow!("rom-infer: {e}"))?;
    type Run<'a> = Box<dyn Fn() -> anyhow::Result<()> + 'a>;
    let runs: [(&str, Run<'_>); 4] = [
        (
            "host f64",
            Box::new(|| {
                std::hint::black_box(rom.predict(&loads));
                Ok(())
            }),
        ),
        (
            "rom-infer f32",
            Box::new(|| {
                std::hint::black_box(f32_model.run(&loads)?);
                Ok(())
            }),
        ),
        (
            // The same steps without building the output: what the output costs.
            "rom-infer f32, steps only",
            Box::new(|| {
                let mut state = steps_only.new_state();
                for k in 0..loads.cols() {
                    let c = loads.col(k);
                    let f = std::array::from_fn(|i| c[i] as f32);
                    std::hint::black_box(steps_only.step(&mut state, &f));
                }
                Ok(())
            }),
        ),
        (
            "rom-infer int8",
            Box::new(|| {
                std::hint::black_box(int8_model.run(&loads)?);
                Ok(())
            }),
        ),
    ];
    println!(
        "ROM prediction of {} steps (500 s), best of {repeat}:",
        loads.cols()
    );
    for (name, run) in runs {
        let (mut best_wall, mut best_cpu) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..repeat {
            let sw = Stopwatch::start();
            run()?;
            let t = sw.elapsed();
            best_wall = best_wall.min(t.wall_s);
            best_cpu = best_cpu.min(t.cpu_s);
        }
        println!(
            "  {name:<26} {:7.1} ms on-CPU, {:7.1} ms wall",
            best_cpu * 1e3,
            best_wall * 1e3
        );
    }
    Ok(())
}
