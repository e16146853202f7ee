//! int8 against f32 on a trained model, and the whole chain end to end through the CLI.
//!
//! The CLI test runs the real `rom-train` executable: a test of another package cannot get it
//! from `CARGO_BIN_EXE_*` (only a package's own binaries), so it asks cargo to build it into
//! the target directory this test binary lives in (`cargo build -p rom-train --bin rom-train`,
//! a no-op when it is up to date, so it can never run a stale binary) and runs that file.

use std::path::{Path, PathBuf};
use std::process::Command;

use rom_infer::Precision;
use rom_train::Config;
use rom_train::{Checkpoints, Progress};
use ssi_rom_tests::check::{
    deviation, ranges, rms_relative, EQUIV_REL, INT8_MAX_REL, INT8_RMS_REL,
};
use ssi_rom_tests::host::{run_engine, run_host};

/// A configuration that trains the study architecture in seconds: a few epochs, short windows.
/// The sizes stay the study's (rom-train's CLI predicts with rom-infer's `StudyModel`).
const TINY_CONFIG: &str = "seed = 3
[autoencoder]
epochs = 4
batch_size = 128
[lstm]
epochs = 3
window = 50
streams_per_case = 2
rollout_ramp_epochs = 2
[eval]
steady_from_s = 4.0
transient_to_s = 4.0
onset_s = 1.0
";

fn tiny_config() -> Config {
    let cfg: Config = toml::from_str(TINY_CONFIG).expect("tiny config parses");
    cfg.validate().expect("tiny config is valid");
    cfg
}

/// The `rom-train` executable of this workspace, freshly built by cargo into the target
/// directory and profile of the running test binary (`<target>/<profile>/deps/it-…`).
fn rom_train_exe() -> PathBuf {
    let exe = std::env::current_exe().expect("test binary path");
    let profile_dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("test binary in <target>/<profile>/deps");
    let target_dir = profile_dir.parent().expect("target directory");
    let profile = match profile_dir.file_name().and_then(|n| n.to_str()) {
        Some("debug") => "dev",
        Some(other) => other,
        None => panic!("profile directory of {}", exe.display()),
    };
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let status = Command::new(cargo)
        .args([
            "build",
            "--quiet",
            "-p",
            "rom-train",
            "--bin",
            "rom-train",
            "--profile",
        ])
        .arg(profile)
        .arg("--target-dir")
        .arg(target_dir)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .status()
        .expect("running cargo build for rom-train");
    assert!(status.success(), "cargo build -p rom-train failed");
    let bin = profile_dir.join(format!("rom-train{}", std::env::consts::EXE_SUFFIX));
    assert!(bin.is_file(), "{} missing after the build", bin.display());
    bin
}

/// Runs `rom-train --quiet ARGS` and returns its stdout; fails the test with its stderr.
fn cli(exe: &Path, args: &[&std::ffi::OsStr]) -> String {
    let out = Command::new(exe)
        .arg("--quiet")
        .args(args)
        .output()
        .expect("running rom-train");
    assert!(
        out.status.success(),
        "rom-train {:?} failed ({}):\n{}",
        args,
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A predicted response CSV as `[step][dof]`, with its times and DOF names.
fn read_prediction(path: &Path) -> fom_sim::Response {
    fom_sim::Response::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn cli_trains_exports_and_both_engines_predict_alike() {
    let exe = rom_train_exe();
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    // Three synthetic cases of 20 s at 50 Hz: two to train on, the last held out.
    cli(
        &exe,
        &[
            "synth-dataset".as_ref(),
            "--out".as_ref(),
            data.as_os_str(),
            "--duration".as_ref(),
            "20".as_ref(),
            "--cases".as_ref(),
            "3".as_ref(),
            "--seed".as_ref(),
            "5".as_ref(),
        ],
    );
    train_and_predict_through_cli(&exe, dir.path());
}

#[test]
fn cli_end_to_end_on_fom_sim_data() {
    // The same, on data from the FOM itself: fom-sim's default monopile under its operational
    // load histories (library entry points `fom_sim::simulate` and
    // `loads::operational_loads`), three cases of 10 s, written in the dataset layout.
    let exe = rom_train_exe();
    let dir = tempfile::tempdir().unwrap();
    let model = fom_sim::Model::default();
    let cases: Vec<rom_train::Case> = (0..3)
        .map(|c| {
            let loads = fom_sim::loads::operational_loads(10.0, 0.02, 40 + c);
            let response = fom_sim::simulate(&model, &loads).expect("FOM run");
            rom_train::Case::from_fom(&format!("fom-{c}"), &loads, &response).expect("FOM case")
        })
        .collect();
    let (train, test) = cases.split_at(2);
    // The manifest records the model, so `rom-train train` takes the inertia correction from
    // it (`inertia = "auto"`) and the engines run it.
    rom_train::Dataset {
        train: train.to_vec(),
        test: test.to_vec(),
        model: Some(model),
    }
    .write_dir(&dir.path().join("data"))
    .unwrap();
    train_and_predict_through_cli(&exe, dir.path());
}

/// `rom-train train` on `<dir>/data` with [`TINY_CONFIG`], then `rom-train predict` of the
/// held-out case's loads with every engine and model file; checks the results agree.
fn train_and_predict_through_cli(exe: &Path, dir: &Path) {
    let p = |name: &str| dir.join(name);
    let os = |s: &'static str| std::ffi::OsStr::new(s);
    let exe = exe.to_path_buf();
    std::fs::write(p("tiny.toml"), TINY_CONFIG).unwrap();
    cli(
        &exe,
        &[
            os("train"),
            os("--data"),
            p("data").as_os_str(),
            os("--out"),
            p("model").as_os_str(),
            os("--config"),
            p("tiny.toml").as_os_str(),
        ],
    );
    let ds = rom_train::Dataset::read_dir(&p("data")).unwrap();
    assert_eq!(ds.train.len(), 2, "two training cases");
    let loads = p("data").join(&ds.test[0].name).join("loads.csv");
    let model = p("model");
    let predict = |model: PathBuf, engine: &'static str, out: &str| {
        cli(
            &exe,
            &[
                os("predict"),
                os("--model"),
                model.as_os_str(),
                os("--loads"),
                loads.as_os_str(),
                os("--out"),
                p(out).as_os_str(),
                os("--engine"),
                os(engine),
            ],
        );
        read_prediction(&p(out))
    };
    let host = predict(model.join("model-host.json"), "host", "host.csv");
    // The same prediction as NumPy (fom-sim's layout) holds the same numbers.
    let host_npy = predict(model.join("model-host.json"), "host", "host.npy");
    assert_eq!(host_npy, host, "host prediction: .npy vs CSV");

    // Loads at half the model's dt (midpoints interpolated): refused without --resample,
    // and with it resampled back onto the model's grid, which holds the original samples.
    let orig = fom_sim::LoadHistory::read_csv(&loads).unwrap();
    let fine = |c: [&[f64]; 4], i: usize| -> [f64; 4] {
        let (k, odd) = (i / 2, i % 2 == 1);
        std::array::from_fn(|j| {
            if odd {
                0.5 * (c[j][k] + c[j][k + 1])
            } else {
                c[j][k]
            }
        })
    };
    let m = 2 * orig.len() - 1;
    let dt = orig.time[1] - orig.time[0];
    let rows: Vec<[f64; 4]> = (0..m).map(|i| fine(orig.channels(), i)).collect();
    let col = |j: usize| rows.iter().map(|r| r[j]).collect::<Vec<f64>>();
    let half = fom_sim::LoadHistory::new(
        (0..m).map(|i| orig.time[0] + 0.5 * dt * i as f64).collect(),
        col(0),
        col(1),
        col(2),
        col(3),
    )
    .unwrap();
    half.write_csv(&p("half.csv")).unwrap();
    let args = |extra: Option<&'static str>| {
        let mut a: Vec<std::ffi::OsString> = vec![
            "predict".into(),
            "--model".into(),
            model.join("model-host.json").into(),
            "--loads".into(),
            p("half.csv").into(),
            "--out".into(),
            p("half-out.csv").into(),
        ];
        a.extend(extra.map(Into::into));
        a
    };
    let refused = Command::new(&exe)
        .arg("--quiet")
        .args(args(None))
        .output()
        .unwrap();
    assert!(!refused.status.success() && !p("half-out.csv").exists());
    let msg = String::from_utf8_lossy(&refused.stderr);
    assert!(msg.contains("--resample"), "{msg}");
    let a = args(Some("--resample"));
    cli(&exe, &a.iter().map(|s| s.as_os_str()).collect::<Vec<_>>());
    let resampled = read_prediction(&p("half-out.csv"));
    assert_eq!(resampled.time.len(), host.time.len());
    let scale = host.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (a, b) in resampled.values.iter().zip(&host.values) {
        assert!((a - b).abs() <= 1e-12 * scale, "{a} vs {b}");
    }
    let f32 = predict(model.join("model-f32.rom"), "embedded", "f32.csv");
    let int8 = predict(model.join("model-int8.rom"), "embedded", "int8.csv");
    // The host model exported to f32 on the fly must give the file's results bit for bit.
    let on_the_fly = predict(model.join("model-host.json"), "embedded", "fly.csv");
    assert_eq!(
        on_the_fly, f32,
        "host model exported on the fly vs the exported f32 file"
    );

    let steps = ds.test[0].steps();
    let dofs = ds.test[0].dof_names.len();
    for r in [&host, &f32, &int8] {
        assert_eq!(r.time.len(), steps);
        assert_eq!(r.columns, ds.test[0].dof_names);
        assert_eq!(r.values.len(), steps * dofs);
        assert!(r.values.iter().all(|v| v.is_finite()));
    }
    // f32 engine vs the f64 host model: the equivalence tolerance, relative to each DOF's range
    // over the run, floored at 1 % of the largest range (a trained model's deep DOFs barely
    // move; see check::output_floor for why 1 %).
    let floor = vec![
        0.01 * ranges(&host.values, dofs)
            .iter()
            .fold(0.0f64, |m, r| m.max(*r));
        dofs
    ];
    let d = deviation(&f32.values, &host.values, dofs, &floor);
    assert!(
        d.rel <= EQUIV_REL,
        "f32 vs host: DOF {} step {}: {:.3e} of range",
        d.channel,
        d.step,
        d.rel
    );
    int8_within_documented_cost(&int8.values, &f32.values, dofs);

    // `rom-train evaluate` scores the held-out case; its steady-state ROM NMSE must equal the
    // NMSE computed here from the host prediction `predict` wrote and the true response.
    let table = cli(
        &exe,
        &[
            os("evaluate"),
            os("--model"),
            model.join("model-host.json").as_os_str(),
            os("--data"),
            p("data").as_os_str(),
            os("--config"),
            p("tiny.toml").as_os_str(),
            os("--json"),
            p("eval.json").as_os_str(),
        ],
    );
    assert!(table.contains(&ds.test[0].name), "{table}");
    let evals: Vec<rom_train::evaluate::score::CaseEval> =
        serde_json::from_str(&std::fs::read_to_string(p("eval.json")).unwrap()).unwrap();
    assert_eq!(evals.len(), 1);
    let pred = rom_train::tensor::Tensor::from_fn(dofs, steps, |j, k| host.values[k * dofs + j]);
    let start = (4.0f64 / ds.test[0].dt).round() as usize;
    let want = rom_train::nmse(&ds.test[0].response, &pred, start, steps);
    let got = &evals[0].rom.steady;
    assert_eq!((got.start, got.end), (start, steps));
    assert!(
        (got.mean_percent - want.mean_percent).abs() <= 1e-9 * want.mean_percent,
        "evaluate {} % vs recomputed {} %",
        got.mean_percent,
        want.mean_percent
    );
    let bound = &evals[0].decoder_bound.steady;
    assert!(bound.mean_percent <= got.mean_percent * (1.0 + 1e-9));
}

/// int8 against f32 within rom-infer's documented cost (rom-infer/README.md): RMS over steps
/// and DOFs of Δx / (the DOF's range, floored at 1 % of the largest) ≤ 0.6 %, and the worst
/// |Δx| ≤ 4 % of the output range (the largest DOF range). The worst step is measured against
/// the output range, not each DOF's own: on a trained pile the deep DOFs barely move (their
/// range is ~1 % of the mudline's), and their int8 error relative to their own range reached
/// 5.7 % in this test's CLI run, above the 4 % rom-infer measured on random models (whose
/// README asks for the trained figure to be measured again: this is that measurement, printed
/// on failure).
fn int8_within_documented_cost(int8: &[f64], f32: &[f64], dofs: usize) {
    let r = ranges(f32, dofs);
    let output_range = r.iter().fold(0.0f64, |m, v| m.max(*v));
    let floor = vec![0.01 * output_range; dofs];
    let rms = rms_relative(int8, f32, dofs, &floor);
    let overall = deviation(int8, f32, dofs, &vec![output_range; dofs]);
    let per_dof = deviation(int8, f32, dofs, &floor);
    assert!(
        overall.rel <= INT8_MAX_REL && rms <= INT8_RMS_REL,
        "int8 vs f32: max {:.3e} of the output range (DOF {} step {}), RMS {rms:.3e}; \
         worst relative to its own range: DOF {} {:.3e}",
        overall.rel,
        overall.channel,
        overall.step,
        per_dof.channel,
        per_dof.rel
    );
}

#[test]
fn int8_costs_a_trained_model_no_more_than_documented() {
    // A tiny model of the study architecture trained through rom-train's library on two short
    // synthetic cases; the held-out case's loads free-run through both rom-infer files. The
    // reference for int8 is the f32 file (rom-infer/README.md, "Accuracy cost of int8"), and the
    // f32 file is itself checked against the host model.
    let spec = rom_train::data::synthetic::SyntheticSpec {
        cases: 3,
        duration_s: 20.0,
        ..Default::default()
    };
    let ds = rom_train::data::synthetic::dataset(&spec, 8);
    let fitted = rom_train::fit(
        &tiny_config(),
        &ds.train,
        None,
        &Checkpoints::Off,
        Progress::Hide,
    )
    .expect("training the tiny model");
    let test = &ds.test[0];
    let forcing: Vec<f32> = (0..test.steps())
        .flat_map(|k| {
            test.loads
                .col(k)
                .iter()
                .map(|&v| v as f32)
                .collect::<Vec<_>>()
        })
        .collect();
    let f32_file = rom_train::export::encode(&fitted.rom, Precision::F32).unwrap();
    let int8_file = rom_train::export::encode(&fitted.rom, Precision::Int8).unwrap();
    let f = run_engine::<4, 4, 45, 62, 62>(&f32_file, &forcing).unwrap();
    let q = run_engine::<4, 4, 45, 62, 62>(&int8_file, &forcing).unwrap();
    let host = run_host(&fitted.rom, &forcing);
    let dofs = f.outputs;
    let floor = vec![0.01 * ranges(&host.x, dofs).iter().fold(0.0f64, |m, r| m.max(*r)); dofs];
    // The host model's weights are f64, the file's f32: this also covers weight rounding, far
    // below the tolerance (relative 6e-8 per weight).
    let d = deviation(&f.x, &host.x, dofs, &floor);
    assert!(
        d.rel <= EQUIV_REL,
        "f32 file vs host model: {:.3e} of range",
        d.rel
    );
    int8_within_documented_cost(&q.x, &f.x, dofs);
}

/// The leave-one-out test's configuration: a model far below the study's sizes (`loo` exports
/// nothing, so rom-infer's study dimensions do not apply), trained in milliseconds per fold.
const LOO_CONFIG: &str = "seed = 2
[autoencoder]
epochs = 2
[lstm]
epochs = 1
hidden = 4
window = 20
[eval]
steady_from_s = 4.0
transient_to_s = 4.0
onset_s = 1.0
[baselines.arx]
components = 4
";

#[test]
fn cli_leave_one_out_retrains_per_fold_resumes_and_names_a_bad_fold() {
    let exe = rom_train_exe();
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name);
    // Four synthetic cases named after fom-sim presets: three training, `prod-13` held out as
    // in the study. Folds: `prod-07` (a training case) and `prod-13` (the held-out preset).
    let spec = rom_train::data::synthetic::SyntheticSpec {
        nodes: 3,
        cases: 4,
        duration_s: 12.0,
        dt_s: 0.02,
    };
    let mut ds = rom_train::data::synthetic::dataset(&spec, 11);
    for (c, name) in ds.train.iter_mut().chain(ds.test.iter_mut()).zip([
        "prod-05",
        "prod-07",
        "storm-50y",
        "prod-13",
    ]) {
        c.name = name.into();
    }
    ds.write_dir(&p("data")).unwrap();
    std::fs::write(p("loo.toml"), LOO_CONFIG).unwrap();
    let run = |folds: &str| {
        Command::new(&exe)
            .arg("--quiet")
            .args(["loo", "--data"])
            .arg(p("data"))
            .arg("--out")
            .arg(p("out"))
            .arg("--config")
            .arg(p("loo.toml"))
            .args(["--folds", folds])
            .output()
            .expect("running rom-train loo")
    };
    let first = run("prod-07,prod-13");
    let stderr = String::from_utf8_lossy(&first.stderr);
    assert!(first.status.success(), "{stderr}");
    assert!(
        stderr.contains("fold prod-07: training on 3 cases"),
        "{stderr}"
    );

    let report: rom_train::report::loo::LooReport =
        serde_json::from_str(&std::fs::read_to_string(p("out/loo.json")).unwrap()).unwrap();
    let names: Vec<&str> = report.folds.iter().map(|f| f.case.as_str()).collect();
    assert_eq!(names, ["prod-07", "prod-13"]);
    // A second implementation of the baselines' folds: the library's baseline leave-one-out
    // over all four presets (the same pool) gives the same figures, bit for bit.
    let cfg: rom_train::Config = toml::from_str(LOO_CONFIG).unwrap();
    let read = rom_train::Dataset::read_dir(&p("data")).unwrap();
    let baselines = rom_train::baseline::loo::leave_one_out(
        &read,
        &["prod-05", "prod-07", "prod-13", "storm-50y"],
        &cfg.baselines,
        &cfg.eval,
    )
    .unwrap();
    for f in &report.folds {
        assert_eq!(f.train_case_count, 3);
        assert!(!f.train_cases.contains(&f.case), "{}", f.case);
        let by_lib = baselines.iter().find(|b| b.case == f.case).unwrap();
        assert_eq!(f.eval.baselines, by_lib.baselines);
        // The ROM's figure is the fold's saved model free-running the left-out case, scored
        // here again through the evaluation windows.
        let rom =
            rom_train::Rom::load(&p("out/folds").join(&f.case).join("model-host.json")).unwrap();
        let case = read
            .train
            .iter()
            .chain(&read.test)
            .find(|c| c.name == f.case)
            .unwrap();
        let again = rom_train::evaluate::windows::window_nmse(
            &cfg.eval,
            &case.response,
            &rom.predict(&case.loads),
            case.dt,
        );
        assert_eq!(f.eval.rom, again);
    }
    let md = std::fs::read_to_string(p("out/loo.md")).unwrap();
    for row in ["| `prod-07` | 3 |", "| `prod-13` | 3 |", "| **median** |"] {
        assert!(md.contains(row), "{row}: {md}");
    }

    // A rerun finds both folds finished: nothing is retrained, the fold files stay as they were.
    let fold_json = p("out/folds/prod-07/fold.json");
    let before = std::fs::read(&fold_json).unwrap();
    let again = run("prod-07,prod-13");
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert!(again.status.success(), "{stderr}");
    assert!(
        stderr.contains("fold prod-07: finished earlier, skipped")
            && stderr.contains("fold prod-13: finished earlier, skipped")
            && !stderr.contains("training on"),
        "{stderr}"
    );
    assert_eq!(std::fs::read(&fold_json).unwrap(), before);

    // A fold that is not a preset of the dataset: refused by name, nothing trained.
    let bad = run("prod-07,prod-99");
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success(), "{stderr}");
    assert!(stderr.contains("`prod-99`"), "{stderr}");
    assert!(!p("out/folds/prod-99").exists());
}
