//! Writes the seeded random study models and a forcing sequence for the firmware check, and
//! prints host rom-infer's outputs for them in the firmware's line format.
//!
//! ```text
//! cargo run --release -p rom-infer --features std --example make_model -- OUT_DIR [SEED] [STEPS]
//! ```
//! writes `OUT_DIR/study_{f32,int8,fixed16,fixed8}.postcard`, `forcing.bin` (LE f32
//! `[step][fx, fy, mx, my]`) and `expected_{f32,int8,fixed16,fixed8}.txt` (one `S<k>` line per
//! step: 62 output and 4 latent f32 bit patterns in hex); the same for the play model
//! (`study_play8_*`), for the play model with a play mix (`study_mix8_*`) and for that model
//! with an inertia correction (`study_inertia8_*`, format version 6), every precision, and for a
//! model of the hysteretic default's shape (`study_mix32_*`, 32 operators per channel, f32 and
//! int8), which the C API's check runs.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use rom_infer::{encode, random_forcing, Dims, ModelSpec, Precision, StudyPlayModel};

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(
        args.next()
            .ok_or("usage: make_model OUT_DIR [SEED] [STEPS]")?,
    );
    let parse = |a: Option<String>, default: u64| -> Result<u64, String> {
        a.map_or(Ok(default), |s| {
            s.parse().map_err(|e| format!("`{s}`: {e}"))
        })
    };
    let seed = parse(args.next(), 2026)?;
    let steps = parse(args.next(), 200)? as usize;
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let write = |name: &str, bytes: &[u8]| -> Result<(), String> {
        let p = out.join(name);
        std::fs::write(&p, bytes).map_err(|e| format!("{}: {e}", p.display()))
    };

    let spec = ModelSpec::random(seed, Dims::STUDY);
    let forcing = random_forcing(seed + 1, &spec, steps);
    write(
        "forcing.bin",
        &forcing
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect::<Vec<u8>>(),
    )?;
    let precisions = [
        (Precision::F32, "f32"),
        (Precision::Int8, "int8"),
        (Precision::Fixed16, "fixed16"),
        (Precision::Fixed8, "fixed8"),
    ];
    for (precision, tag) in precisions {
        let file = encode(&spec, precision).map_err(|e| e.to_string())?;
        write(&format!("study_{tag}.postcard"), &file)?;
        let text = expected::<0>(&file, &forcing)?;
        write(&format!("expected_{tag}.txt"), text.as_bytes())?;
        println!("{tag}: {} bytes, {steps} steps", file.len());
    }
    // The same study sizes with 8 play operators per channel, a training envelope and a latent
    // skip (35 cubic terms of the forcing, 32 play outputs linearly); each step's line ends
    // with the envelope flag (` | 1` outside, ` | 0` inside).
    let play =
        ModelSpec::random_with_play(seed, Dims::STUDY, 8, true).with_random_skip(seed, false);
    for (precision, tag) in precisions {
        let file = encode(&play, precision).map_err(|e| e.to_string())?;
        write(&format!("study_play8_{tag}.postcard"), &file)?;
        let text = expected::<8>(&file, &forcing)?;
        write(&format!("expected_play8_{tag}.txt"), text.as_bytes())?;
        println!("play8_{tag}: {} bytes, {steps} steps", file.len());
    }
    // The same play model with a play mix (format version 5): each of its 32 operators on its
    // own combination of the four scaled loads; every precision.
    let mixed = play.with_random_play_mix(seed);
    for (precision, tag) in &precisions {
        let file = encode(&mixed, *precision).map_err(|e| e.to_string())?;
        write(&format!("study_mix8_{tag}.postcard"), &file)?;
        let text = expected::<8>(&file, &forcing)?;
        write(&format!("expected_mix8_{tag}.txt"), text.as_bytes())?;
        println!("mix8_{tag}: {} bytes, {steps} steps", file.len());
    }
    // The mixed play model with an inertia correction (format version 6): the same file plus
    // 62 × 4 f32 weights on the second difference of the scaled forcing; every precision.
    let inertia = mixed.with_random_inertia(seed);
    for (precision, tag) in &precisions {
        let file = encode(&inertia, *precision).map_err(|e| e.to_string())?;
        write(&format!("study_inertia8_{tag}.postcard"), &file)?;
        let text = expected::<8>(&file, &forcing)?;
        write(&format!("expected_inertia8_{tag}.txt"), text.as_bytes())?;
        println!("inertia8_{tag}: {} bytes, {steps} steps", file.len());
    }
    // The hysteretic default's shape (rom-train's `configs/hysteretic.toml`): 32 operators per
    // channel (8 thresholds on each of 16 load combinations), a play mix, the envelope and a
    // 163-term skip (the cubic of the loads and the 128 play outputs alone), in f32 and int8.
    let mix32 = ModelSpec::random_with_play(seed, Dims::STUDY, 32, true)
        .with_random_skip(seed, false)
        .with_random_play_mix(seed);
    for (precision, tag) in &precisions[..2] {
        let file = encode(&mix32, *precision).map_err(|e| e.to_string())?;
        write(&format!("study_mix32_{tag}.postcard"), &file)?;
        let text = expected::<32>(&file, &forcing)?;
        write(&format!("expected_mix32_{tag}.txt"), text.as_bytes())?;
        println!(
            "mix32_{tag}: {} bytes, {} skip terms, {steps} steps",
            file.len(),
            mix32.skip_terms()
        );
    }
    Ok(())
}

/// The lines the firmware prints for `file` over `forcing`: every output and latent bit, and
/// for a model with an envelope the per-step flag.
fn expected<const P: usize>(file: &[u8], forcing: &[f32]) -> Result<String, String> {
    {
        let model = StudyPlayModel::<P>::from_bytes(file).map_err(|e| e.to_string())?;
        let mut state = model.new_state();
        let mut text = String::new();
        for (k, fk) in forcing.chunks_exact(4).enumerate() {
            let fk: [f32; 4] = [fk[0], fk[1], fk[2], fk[3]];
            let x = model.step(&mut state, &fk);
            let _ = write!(text, "S{k:04}");
            for v in x {
                let _ = write!(text, " {:08x}", v.to_bits());
            }
            let _ = write!(text, " |");
            for z in state.latent() {
                let _ = write!(text, " {:08x}", z.to_bits());
            }
            if model.has_envelope() {
                let _ = write!(text, " | {}", u8::from(state.outside_envelope()));
            }
            text.push('\n');
        }
        Ok(text)
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("make_model: {e}");
            ExitCode::FAILURE
        }
    }
}
