//! Writes the seeded random model of the hysteretic default's shape for the C API's checks:
//! 32 play operators per forcing channel on their own combinations of the loads (a play mix,
//! format version 5), a training envelope and a 163-term latent skip (the cubic of the loads,
//! 35 terms, and the 128 play outputs alone), and prints host rom-infer's outputs for it in the
//! firmware's line format.
//!
//! ```text
//! cargo run -p rom-infer-c --example make_mix32 -- OUT_DIR [SEED] [STEPS]
//! ```
//! writes `OUT_DIR/study_mix32_{f32,int8}.postcard` and `expected_mix32_{f32,int8}.txt` (one
//! `S<k>` line per step: 62 output and 4 latent f32 bit patterns in hex, then the envelope
//! flag, ` | 1` outside and ` | 0` inside). The forcing is rom-infer's `examples/make_model.rs`
//! sequence for the same seed and steps: when `OUT_DIR/forcing.bin` exists it must be that
//! sequence, otherwise it is written.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use rom_infer::{encode, random_forcing, Dims, ModelSpec, Precision, StudyPlayModel};

/// Play operators per forcing channel of the hysteretic default: 128 in all, 8 thresholds on
/// each of 16 load combinations (8 directions per bending plane), which the format counts as 32
/// per forcing channel.
const PLAY: usize = 32;

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(
        args.next()
            .ok_or("usage: make_mix32 OUT_DIR [SEED] [STEPS]")?,
    );
    let parse = |a: Option<String>, default: u64| -> Result<u64, String> {
        a.map_or(Ok(default), |s| {
            s.parse().map_err(|e| format!("`{s}`: {e}"))
        })
    };
    let seed = parse(args.next(), 2026)?;
    let steps = parse(args.next(), 200)? as usize;
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let path = |name: &str| out.join(name);
    let write = |name: &str, bytes: &[u8]| -> Result<(), String> {
        std::fs::write(path(name), bytes).map_err(|e| format!("{}: {e}", path(name).display()))
    };

    // make_model's forcing: seeded from the study model, whose forcing scales the play model
    // shares.
    let forcing = random_forcing(seed + 1, &ModelSpec::random(seed, Dims::STUDY), steps);
    let forcing_bytes: Vec<u8> = forcing.iter().flat_map(|v| v.to_le_bytes()).collect();
    match std::fs::read(path("forcing.bin")) {
        Ok(existing) if existing == forcing_bytes => {}
        Ok(_) => {
            return Err(format!(
                "{}: not the forcing of seed {seed} and {steps} steps",
                path("forcing.bin").display()
            ))
        }
        Err(_) => write("forcing.bin", &forcing_bytes)?,
    }

    let spec = ModelSpec::random_with_play(seed, Dims::STUDY, PLAY, true)
        .with_random_skip(seed, false)
        .with_random_play_mix(seed);
    for (precision, tag) in [(Precision::F32, "f32"), (Precision::Int8, "int8")] {
        let file = encode(&spec, precision).map_err(|e| e.to_string())?;
        write(&format!("study_mix32_{tag}.postcard"), &file)?;
        let text = expected(&file, &forcing)?;
        write(&format!("expected_mix32_{tag}.txt"), text.as_bytes())?;
        println!(
            "mix32_{tag}: {} bytes, {} skip terms, {steps} steps",
            file.len(),
            spec.skip_terms()
        );
    }
    Ok(())
}

/// The lines the firmware prints for `file` over `forcing`: every output and latent bit and
/// the per-step envelope flag.
fn expected(file: &[u8], forcing: &[f32]) -> Result<String, String> {
    let model = StudyPlayModel::<PLAY>::from_bytes(file).map_err(|e| e.to_string())?;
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
        let _ = write!(text, " | {}", u8::from(state.outside_envelope()));
        text.push('\n');
    }
    Ok(text)
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("make_mix32: {e}");
            ExitCode::FAILURE
        }
    }
}
