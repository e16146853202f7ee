//! Accuracy cost of the smaller precisions: runs the f32 file and the int8, fixed16 and fixed8
//! files of the same seeded random study model side by side in free run on long random forcing
//! and reports, per precision and seed, the largest output difference relative to each DOF's
//! range over the run, the RMS of that relative difference, and the largest latent difference.
//!
//! With `PLAY` = 8 the models are `ModelSpec::random_with_play(seed, STUDY, 8, true)`: 8 play
//! operators per channel and an envelope.
//!
//! ```text
//! cargo run --release -p rom-infer --features std --example accuracy -- [SEEDS] [STEPS] [PLAY]
//! ```

use rom_infer::{encode, random_forcing, Dims, ModelSpec, Precision, StudyPlayModel};

fn main() -> Result<(), rom_infer::Error> {
    let mut args = std::env::args().skip(1).map(|a| a.parse::<usize>().ok());
    let seeds = args.next().flatten().unwrap_or(8);
    let steps = args.next().flatten().unwrap_or(20_000);
    let play = args.next().flatten().unwrap_or(0);
    for precision in [Precision::Int8, Precision::Fixed16, Precision::Fixed8] {
        match play {
            0 => compare::<0>(precision, seeds, steps)?,
            8 => compare::<8>(precision, seeds, steps)?,
            p => {
                eprintln!("accuracy: PLAY {p}: this example runs 0 or 8");
                std::process::exit(2);
            }
        }
    }
    Ok(())
}

fn compare<const P: usize>(
    precision: Precision,
    seeds: usize,
    steps: usize,
) -> Result<(), rom_infer::Error> {
    println!("{precision:?} against F32 ({steps} steps, free run, {P} play operators per channel)");
    println!("seed  max|Δx|/range  rms(Δx/range)  max|Δz|");
    let mut worst = 0.0f64;
    let mut rms_all = Vec::new();
    for seed in 0..seeds as u64 {
        let spec = ModelSpec::random_with_play(seed, Dims::STUDY, P, P > 0);
        let f_file = encode(&spec, Precision::F32)?;
        let q_file = encode(&spec, precision)?;
        let f = StudyPlayModel::<P>::from_bytes(&f_file)?;
        let q = StudyPlayModel::<P>::from_bytes(&q_file)?;
        let (mut fs, mut qs) = (f.new_state(), q.new_state());
        let forcing = random_forcing(1000 + seed, &spec, steps);
        let mut lo = [f64::MAX; 62];
        let mut hi = [f64::MIN; 62];
        let mut diffs = Vec::with_capacity(steps);
        let mut dz = 0.0f64;
        for fk in forcing.chunks_exact(4) {
            let fk: &[f32; 4] = fk.try_into().expect("chunks of 4");
            let xf = *f.step(&mut fs, fk);
            let xq = *q.step(&mut qs, fk);
            let mut d = [0.0f64; 62];
            for (i, (a, b)) in xf.iter().zip(&xq).enumerate() {
                lo[i] = lo[i].min(f64::from(*a));
                hi[i] = hi[i].max(f64::from(*a));
                d[i] = (f64::from(*a) - f64::from(*b)).abs();
            }
            for (a, b) in fs.latent().iter().zip(qs.latent()) {
                dz = dz.max((f64::from(*a) - f64::from(*b)).abs());
            }
            diffs.push(d);
        }
        let (mut max_rel, mut sum_sq, mut n) = (0.0f64, 0.0f64, 0usize);
        for d in &diffs {
            for (i, di) in d.iter().enumerate() {
                let rel = di / (hi[i] - lo[i]).max(f64::MIN_POSITIVE);
                max_rel = max_rel.max(rel);
                sum_sq += rel * rel;
                n += 1;
            }
        }
        let rms = (sum_sq / n as f64).sqrt();
        worst = worst.max(max_rel);
        rms_all.push(rms);
        println!("{seed:4}  {:12.3e}  {:13.3e}  {dz:8.2e}", max_rel, rms);
    }
    let mean_rms = rms_all.iter().sum::<f64>() / rms_all.len().max(1) as f64;
    println!("worst max|Δx|/range {worst:.3e}, mean rms {mean_rms:.3e}\n");
    Ok(())
}
