//! A model whose play operators run on combinations of the loads (`[lstm.play] directions`)
//! through the whole pipeline: every precision's file is written and read back with its play
//! mix, and the report names none as missing.

use rom_train::config::PlayInputs;
use rom_train::pipeline::{self, files};

use crate::{quiet_options, small};

#[test]
fn a_model_with_play_directions_writes_every_precision_with_its_mix() {
    let (ds, mut cfg) = small();
    cfg.autoencoder.epochs = 4;
    cfg.lstm.epochs = 2;
    cfg.lstm.play = Some(PlayInputs {
        fractions: vec![0.1, 0.5],
        directions: 3,
    });
    let dir = tempfile::tempdir().unwrap();
    let m = pipeline::run(&cfg, &ds, dir.path(), &quiet_options()).unwrap();

    // 2 · 3 combinations × 2 thresholds = 12 operators, 3 per load channel in the file.
    for precision in rom_train::export::PRECISIONS {
        let path = dir.path().join(files::model(precision).unwrap());
        let (spec, read) = rom_infer::decode(&std::fs::read(&path).unwrap()).unwrap();
        assert_eq!(read, precision);
        let play = spec.play.as_ref().expect("a play stage");
        assert_eq!(play.per_channel, 3);
        let mix = play.mix.as_ref().expect("a play mix");
        assert_eq!(mix.len(), 4 * 3 * 4);
        if precision.is_fixed() {
            // Fixed point stores each operator's weights in its own unit (FORMAT.md).
            continue;
        }
        // File operator 2 (channel 0, j = 2) is bank input 1 (two thresholds per input): the
        // x–z plane's direction at 60°, cos 60° · fx + sin 60° · my.
        let w = &mix[2 * 4..3 * 4];
        let (c, s) = (60f32.to_radians().cos(), 60f32.to_radians().sin());
        assert!(
            (w[0] - c).abs() < 1e-6 && w[1] == 0.0 && w[2] == 0.0,
            "{w:?}"
        );
        assert!((w[3] - s).abs() < 1e-6, "{w:?}");
    }
    // Every precision is written (read back above), none named as missing.
    assert!(m.not_exported.is_empty(), "{:?}", m.not_exported);
    let report = std::fs::read_to_string(dir.path().join(files::REPORT)).unwrap();
    assert!(!report.contains("No fixed"), "{report}");
}
