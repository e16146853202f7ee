//! `rom-train bench`: time ROM predictions of a 500 s operational load history with the host
//! f64 model and rom-infer's engine (f32, int8, fixed16, fixed8), best of several repetitions.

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

/// rom-infer's f32 steps over `loads` without building the output, for a model file with `P`
/// play operators per channel.
fn steps_only<const P: usize>(file: &[u8], loads: &rom_train::Tensor) -> anyhow::Result<()> {
    let model = rom_infer::StudyPlayModel::<P>::from_bytes(file)
        .map_err(|e| anyhow::anyhow!("rom-infer: {e}"))?;
    let mut state = model.new_state();
    for k in 0..loads.cols() {
        let c = loads.col(k);
        let f = std::array::from_fn(|i| c[i] as f32);
        std::hint::black_box(model.step(&mut state, &f));
    }
    Ok(())
}

/// Prints the fastest wall and on-CPU time of each engine.
pub fn run(args: Args) -> anyhow::Result<()> {
    let repeat = args.repeat.max(1);
    let rom = Rom::load(&args.model)?;
    let loads = loads_tensor(&fom_sim::loads::operational_loads(500.0, rom.dt_s, 7));
    let f32_file = export::encode(&rom, Precision::F32)?;
    let int8_file = export::encode(&rom, Precision::Int8)?;
    let fixed16_file = export::encode(&rom, Precision::Fixed16)?;
    let fixed8_file = export::encode(&rom, Precision::Fixed8)?;
    let (f32_model, int8_model) = (Embedded::parse(&f32_file)?, Embedded::parse(&int8_file)?);
    let (fixed16_model, fixed8_model) = (
        Embedded::parse(&fixed16_file)?,
        Embedded::parse(&fixed8_file)?,
    );
    let per_channel = rom
        .play
        .as_ref()
        .map_or(0, |b| b.operators() / b.channels().max(1));
    type Run<'a> = Box<dyn Fn() -> anyhow::Result<()> + 'a>;
    let runs: [(&str, Run<'_>); 6] = [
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
            Box::new(|| match per_channel {
                0 => steps_only::<0>(&f32_file, &loads),
                4 => steps_only::<4>(&f32_file, &loads),
                8 => steps_only::<8>(&f32_file, &loads),
                p => {
                    anyhow::bail!("bench: no steps-only engine for {p} play operators per channel")
                }
            }),
        ),
        (
            "rom-infer int8",
            Box::new(|| {
                std::hint::black_box(int8_model.run(&loads)?);
                Ok(())
            }),
        ),
        (
            "rom-infer fixed16",
            Box::new(|| {
                std::hint::black_box(fixed16_model.run(&loads)?);
                Ok(())
            }),
        ),
        (
            "rom-infer fixed8",
            Box::new(|| {
                std::hint::black_box(fixed8_model.run(&loads)?);
                Ok(())
            }),
        ),
    ];
    println!(
        "model files: f32 {} B, int8 {} B, fixed16 {} B, fixed8 {} B ({} play operators per \
         channel)",
        f32_file.len(),
        int8_file.len(),
        fixed16_file.len(),
        fixed8_file.len(),
        per_channel
    );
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
