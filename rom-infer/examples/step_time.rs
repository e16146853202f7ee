//! Host time per step, robust to a busy machine: times 300 batches of 100 steps and prints the
//! fastest and the median batch per step (criterion's mean, `benches/step.rs`, includes time the
//! process spends descheduled when other jobs share the cores).
//!
//! ```text
//! cargo run --release -p rom-infer --features std --example step_time
//! ```

use std::hint::black_box;
use std::time::Instant;

use rom_infer::{encode, random_forcing, Dims, ModelSpec, Precision, StudyModel};

fn main() -> Result<(), rom_infer::Error> {
    let spec = ModelSpec::random(2026, Dims::STUDY);
    let forcing = random_forcing(7, &spec, 100);
    for precision in [
        Precision::F32,
        Precision::Int8,
        Precision::Fixed16,
        Precision::Fixed8,
    ] {
        let file = encode(&spec, precision)?;
        let model = StudyModel::from_bytes(&file)?;
        let mut state = model.new_state();
        let mut per_step: Vec<f64> = (0..300)
            .map(|_| {
                let t = Instant::now();
                for fk in forcing.chunks_exact(4) {
                    let fk: &[f32; 4] = fk.try_into().expect("chunks of 4");
                    black_box(model.step(&mut state, black_box(fk)));
                }
                t.elapsed().as_secs_f64() / 100.0
            })
            .collect();
        per_step.sort_by(f64::total_cmp);
        println!(
            "{precision:?}: fastest {:.2} µs/step, median {:.2} µs/step",
            per_step[0] * 1e6,
            per_step[per_step.len() / 2] * 1e6
        );
    }
    Ok(())
}
