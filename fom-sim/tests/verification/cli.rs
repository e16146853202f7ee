//! The command line end to end: `model` round-trips, `simulate` writes CSV and NPY with the
//! requested columns, `pushover` writes its curve.

use std::process::Command;

use fom_sim::{LoadHistory, Model, Response};

fn fom_sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fom-sim"))
}

#[test]
fn model_prints_the_default_model_as_parsable_toml() {
    let o = fom_sim().arg("model").output().unwrap();
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("# embedded length (m)"));
    let parsed = Model::from_toml_str(&text, "stdout".as_ref()).unwrap();
    assert_eq!(parsed, Model::default());
}

#[test]
fn simulate_writes_csv_and_npy_with_the_requested_columns() {
    let dir = tempfile::tempdir().unwrap();
    let loads = dir.path().join("loads.csv");
    let mut h = LoadHistory::zeros(11, 0.1);
    h.fx = (0..11).map(|i| 1e5 * i as f64).collect();
    h.my = (0..11).map(|i| 3e6 * i as f64).collect();
    h.write_csv(&loads).unwrap();
    let npy = dir.path().join("r.npy");
    let o = fom_sim()
        .args(["simulate", "--quiet", "--loads"])
        .arg(&loads)
        .arg("--out")
        .arg(&npy)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = Response::read(&npy).unwrap();
    assert_eq!((r.rows(), r.columns.len()), (51, 62));
    // The library gives the same numbers (the binary is a thin front end).
    let lib = fom_sim::simulate(&Model::default(), &h).unwrap();
    assert_eq!(r.values, lib.values);

    let csv = dir.path().join("r.csv");
    let o = fom_sim()
        .args([
            "simulate",
            "--quiet",
            "--rotations",
            "--spring-forces",
            "--loads",
        ])
        .arg(&loads)
        .arg("--out")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(o.status.success());
    let r = Response::read(&csv).unwrap();
    assert_eq!(r.columns.len(), 6 * 31);
    for name in ["x1", "y31", "rx1", "ry31", "px1", "py31"] {
        assert!(r.column_index(name).is_some(), "{name}");
    }
    // +fx, +my push the head to +x and rotate it positively about +y; the soil resists.
    let last = r.rows() - 1;
    let get = |n: &str| r.column(n).unwrap()[last];
    assert!(get("x1") > 0.0 && get("ry1") > 0.0 && get("px2") > 0.0);
    assert_eq!(get("y1"), 0.0);
}

#[test]
fn pushover_writes_the_head_curve() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("curve.csv");
    let o = fom_sim()
        .args([
            "pushover", "--steps", "5", "--fx", "4e6", "--my", "120e6", "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "factor,fx,fy,mx,my,x1,y1,rx1,ry1");
    assert_eq!(lines.len(), 7);
    assert!(lines[6].starts_with("1,4000000,0,0,120000000,"));
}

#[test]
fn modes_prints_and_writes_the_library_frequencies() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("modes.csv");
    let o = fom_sim()
        .args(["modes", "--count", "2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let system = fom_sim::assembly::System::new(&Model::default()).unwrap();
    let lib = fom_sim::modes::natural_modes(&system, 2).unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert_eq!(rows.len(), 4);
    for (row, m) in rows.iter().zip(&lib) {
        let f: f64 = row.split(',').nth(2).unwrap().parse().unwrap();
        assert_eq!(f, m.frequency_hz);
    }
    // The stdout table carries the same first frequency to four decimals.
    let stdout = String::from_utf8(o.stdout).unwrap();
    assert!(
        stdout.contains(&format!("{:.4}", lib[0].frequency_hz)),
        "{stdout}"
    );
}
