//! The whole job on a synthetic system of the study's sizes.

use rom_train::data::synthetic::SyntheticSpec;
use rom_train::evaluate::score::{evaluate, score};
use rom_train::export::{self, Embedded};
use rom_train::pipeline::{self, files};
use rom_train::report::markdown::{headline, pct, precision_excess, PRECISION_TARGET_POINTS};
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
    // The per-DOF standard deviations are the held-out response's over the steady window, and
    // the report's spread row for the held-out case names the ROM's worst DOF by its name.
    let test = &ds.test[0];
    let steady =
        rom_train::evaluate::windows::windows(&cfg.eval, test.response.cols(), test.dt)[0].clone();
    let std = rom_train::evaluate::nmse::window_std(&test.response, steady.start, steady.end);
    assert_eq!(h.steady_std_m, std);
    assert_eq!(m.dof_names, test.dof_names);
    let spread = rom_train::report::dof_spread::spread(
        &h.rom.steady,
        &h.steady_std_m,
        &h.rom_steady_offset_m,
    )
    .unwrap();
    let offset = spread.offset_percent.unwrap();
    assert!(
        offset >= 0.0 && offset <= spread.mean_percent * (1.0 + 1e-9),
        "{spread:?}"
    );
    let row = format!(
        "| {} | {} | {} | {} | {} | {}:",
        h.case,
        pct(spread.mean_percent),
        pct(offset),
        pct(spread.median_percent),
        pct(spread.pooled_percent),
        m.dof_names[spread.worst.index]
    );
    assert!(report.contains(&row), "{row}\n{report}");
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
        files::FIXED16,
        files::FIXED8,
        files::METRICS,
        files::REPORT,
    ] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
    // One file per precision, in the pipeline's order: each loads in rom-infer at its own
    // precision, is the size the metrics state, and runs the held-out case to a finite
    // prediction whose NMSE is the one reported.
    let names: Vec<&str> = m.embedded.iter().map(|e| e.precision.as_str()).collect();
    assert_eq!(names, ["f32", "int8", "fixed16", "fixed8"]);
    for (precision, e) in export::PRECISIONS.into_iter().zip(&m.embedded) {
        let bytes = std::fs::read(dir.path().join(files::model(precision).unwrap())).unwrap();
        assert_eq!(bytes.len(), e.bytes, "{}", e.precision);
        let engine = Embedded::parse(&bytes).unwrap();
        assert_eq!(engine.precision(), precision);
        let scored = score(&engine, &ds.test[0], &cfg.eval).unwrap();
        assert!(scored.prediction.data().iter().all(|v| v.is_finite()));
        assert_eq!(scored.nmse, e.rom, "{}", e.precision);
        for w in [&e.rom.steady, &e.rom.transient, &e.rom.after_onset] {
            assert!(w.mean_percent.is_finite(), "{}: {w:?}", e.precision);
        }
        assert_eq!(e.other_held_out.len(), m.other_held_out.len());
        assert!(
            report.contains(&format!("| {} | {} B |", e.precision, e.bytes)),
            "{report}"
        );
    }
    // The 8-bit files are smaller than the 16-bit one, which is smaller than f32.
    assert!(m.embedded[3].bytes < m.embedded[2].bytes && m.embedded[2].bytes < m.embedded[0].bytes);
    // The report and the headline state the accuracy target against f32 for each of the
    // three other precisions.
    let excess = precision_excess(&m);
    assert_eq!(excess.len(), 3);
    for (name, worst, met) in &excess {
        assert!(worst.is_finite(), "{name}");
        assert_eq!(*met, *worst <= PRECISION_TARGET_POINTS);
        assert!(report.contains(&format!(
            "- {name}: worst excess over f32 {worst:+.4} points"
        )));
        assert!(headline(&m).contains(&format!("{name} vs f32")));
    }
    // `predict --precision` exports the host model at that precision and runs it: the same
    // displacements as the pipeline's file of that precision. A `.rom` file of another
    // precision is refused with the reason.
    let loads = dir.path().join("loads.csv");
    ds.test[0].load_history().write_csv(&loads).unwrap();
    let out_csv = dir.path().join("fixed8.csv");
    let run = |args: &[&std::ffi::OsStr]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_rom-train"))
            .args(args)
            .output()
            .unwrap()
    };
    let host = dir.path().join(files::HOST);
    let ok = run(&[
        "predict".as_ref(),
        "--model".as_ref(),
        host.as_os_str(),
        "--loads".as_ref(),
        loads.as_os_str(),
        "--out".as_ref(),
        out_csv.as_os_str(),
        "--engine".as_ref(),
        "embedded".as_ref(),
        "--precision".as_ref(),
        "fixed8".as_ref(),
    ]);
    let stderr = String::from_utf8_lossy(&ok.stderr);
    assert!(ok.status.success(), "{stderr}");
    assert!(stderr.contains("fixed8 weights"), "{stderr}");
    let fixed8 = std::fs::read(dir.path().join(files::FIXED8)).unwrap();
    let want = Embedded::parse(&fixed8)
        .unwrap()
        .run(&ds.test[0].loads)
        .unwrap();
    let text = std::fs::read_to_string(&out_csv).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').skip(1).map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), want.cols());
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row.len(), want.rows());
        for (d, v) in row.iter().enumerate() {
            let w = want.get(d, k);
            assert!(
                (v - w).abs() <= 1e-12 * w.abs().max(1e-12),
                "{d} {k}: {v} vs {w}"
            );
        }
    }
    let f8 = dir.path().join(files::FIXED8);
    let refused = run(&[
        "predict".as_ref(),
        "--model".as_ref(),
        f8.as_os_str(),
        "--loads".as_ref(),
        loads.as_os_str(),
        "--out".as_ref(),
        out_csv.as_os_str(),
        "--precision".as_ref(),
        "f32".as_ref(),
    ]);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success());
    assert!(
        stderr.contains("holds fixed8 weights, --precision asks for f32"),
        "{stderr}"
    );
    // `evaluate --precision` scores the engine at that precision beside the host model:
    // the same NMSE as the pipeline's file of that precision.
    let data = dir.path().join("data");
    ds.write_dir(&data).unwrap();
    let toml = dir.path().join("cfg.toml");
    std::fs::write(&toml, cfg.to_toml()).unwrap();
    let json = dir.path().join("eval.json");
    let ok = run(&[
        "evaluate".as_ref(),
        "--model".as_ref(),
        host.as_os_str(),
        "--data".as_ref(),
        data.as_os_str(),
        "--config".as_ref(),
        toml.as_os_str(),
        "--no-baselines".as_ref(),
        "--precision".as_ref(),
        "fixed16".as_ref(),
        "--precision".as_ref(),
        "int8".as_ref(),
        "--json".as_ref(),
        json.as_os_str(),
    ]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let evals: Vec<rom_train::evaluate::score::CaseEval> =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(evals[0].case, ds.test[0].name);
    let labels: Vec<&str> = evals[0]
        .baselines
        .iter()
        .map(|b| b.model.as_str())
        .collect();
    assert_eq!(labels, ["ROM, rom-infer fixed16", "ROM, rom-infer int8"]);
    assert_eq!(evals[0].baselines[0].nmse, m.embedded[2].rom);
    assert_eq!(evals[0].baselines[1].nmse, m.embedded[1].rom);
    // metrics.json holds the same results.
    let json = std::fs::read_to_string(dir.path().join(files::METRICS)).unwrap();
    let back: rom_train::report::metrics::Metrics = serde_json::from_str(&json).unwrap();
    assert_eq!(back.embedded, m.embedded);
    // The host model file reloads to the same predictions.
    let rom = Rom::load(&dir.path().join(files::HOST)).unwrap();
    let again = evaluate(&rom, &[], &ds.test[0], &cfg.eval).unwrap().scores;
    assert_eq!(again.rom, h.rom);
}
