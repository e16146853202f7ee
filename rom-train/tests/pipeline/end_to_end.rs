//! The whole job on a synthetic system of the study's sizes.

use rom_train::data::synthetic::SyntheticSpec;
use rom_train::evaluate::score::evaluate;
use rom_train::pipeline::{self, files};
use rom_train::Rom;

use crate::{quiet_options, small_with};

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
    let m = pipeline::run(&cfg, &ds, dir.path(), &opts).unwrap();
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
    // Every figure was drawn (text in the bundled font included) and the report shows it.
    let report = std::fs::read_to_string(dir.path().join(files::REPORT)).unwrap();
    assert!(!report.contains("could not be drawn"), "{report}");
    for f in [
        "ae_steady.png",
        "ae_transient.png",
        "rom_steady.png",
        "rom_transient.png",
        "loss.png",
    ] {
        assert!(report.contains(&format!("![{f}]({f})")), "{f}");
        let png = std::fs::read(dir.path().join(f)).unwrap();
        assert_eq!(&png[1..4], b"PNG", "{f}");
    }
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
    let again = evaluate(&rom, &[], &ds.test[0], &cfg.eval).unwrap().scores;
    assert_eq!(again.rom, h.rom);
}
