//! Bad input through the command line: a clear message naming the file and the line or
//! field, a non-zero exit, and no output file.

use std::path::Path;
use std::process::Command;

const GOOD_LOADS: &str = "time,fx,fy,mx,my\n0,0,0,0,0\n0.1,1e6,0,0,3e7\n0.2,1e6,0,0,3e7\n";

/// Runs `fom-sim simulate` on the given model and loads text in a fresh directory; returns
/// (exit success, stderr, whether the output file exists).
fn simulate(model: Option<&str>, loads: &str) -> (bool, String, bool) {
    let dir = tempfile::tempdir().unwrap();
    let loads_path = dir.path().join("loads.csv");
    std::fs::write(&loads_path, loads).unwrap();
    let out = dir.path().join("out.csv");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_fom-sim"));
    cmd.arg("simulate")
        .arg("--loads")
        .arg(&loads_path)
        .arg("--out")
        .arg(&out)
        .arg("--quiet");
    if let Some(m) = model {
        let p = dir.path().join("model.toml");
        std::fs::write(&p, m).unwrap();
        cmd.arg("--model").arg(&p);
    }
    let o = cmd.output().unwrap();
    let leftovers = std::fs::read_dir(dir.path()).unwrap().count();
    let expected = if model.is_some() { 2 } else { 1 };
    assert_eq!(
        leftovers - usize::from(out.exists()),
        expected,
        "no temporary files left behind"
    );
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        Path::new(&out).exists(),
    )
}

fn rejects(model: Option<&str>, loads: &str, needles: &[&str]) {
    let (ok, err, written) = simulate(model, loads);
    assert!(!ok, "must fail: {err}");
    assert!(!written, "no output on failure");
    for n in needles {
        assert!(err.contains(n), "message lacks {n:?}: {err}");
    }
}

#[test]
fn good_input_runs() {
    let (ok, err, written) = simulate(None, GOOD_LOADS);
    assert!(ok && written, "{err}");
}

#[test]
fn negative_sizes() {
    rejects(
        Some("[pile]\nouter_diameter = -9.5\n"),
        GOOD_LOADS,
        &["model.toml", "pile.outer_diameter"],
    );
    rejects(
        Some("[pile]\nelements = -3\n"),
        GOOD_LOADS,
        &["model.toml", "line 2", "elements"],
    );
}

#[test]
fn layer_gaps_and_overlaps() {
    let layers = |top2: &str| {
        format!(
            "[[soil.layers]]\ntop = 0.0\nbottom = 12.0\npy = {{ type = \"linear\", modulus = 1e8 }}\n\
             [[soil.layers]]\ntop = {top2}\nbottom = 30.0\npy = {{ type = \"linear\", modulus = 1e8 }}\n"
        )
    };
    rejects(
        Some(&layers("14.0")),
        GOOD_LOADS,
        &["model.toml", "soil.layers[1].top", "gap"],
    );
    rejects(
        Some(&layers("10.0")),
        GOOD_LOADS,
        &["model.toml", "soil.layers[1].top", "overlap"],
    );
    let short =
        "[[soil.layers]]\ntop = 0.0\nbottom = 20.0\npy = { type = \"linear\", modulus = 1e8 }\n";
    rejects(Some(short), GOOD_LOADS, &["soil.layers[0].bottom", "toe"]);
}

#[test]
fn non_monotonic_table() {
    let m = "[[soil.layers]]\ntop = 0.0\nbottom = 30.0\n\
             py = { type = \"table\", depths = [0.0, 30.0], y = [0.0, 0.02, 0.01], p = [[0.0, 1e5, 2e5], [0.0, 1e6, 2e6]] }\n";
    rejects(
        Some(m),
        GOOD_LOADS,
        &["model.toml", "soil.layers[0].py.y[2]", "increase"],
    );
}

#[test]
fn unknown_keys_and_syntax_errors() {
    rejects(
        Some("[solver]\ndt = 0.01\ntimestep = 0.01\n"),
        GOOD_LOADS,
        &["model.toml", "line 3", "timestep"],
    );
    rejects(
        Some("[dampign]\n"),
        GOOD_LOADS,
        &["model.toml", "line 1", "dampign"],
    );
    rejects(Some("[pile\n"), GOOD_LOADS, &["model.toml", "line 1"]);
}

#[test]
fn missing_load_columns() {
    rejects(
        None,
        "time,fx,fy,mx\n0,0,0,0\n1,0,0,0\n",
        &["loads.csv:1", "`my`"],
    );
}

#[test]
fn nan_in_loads() {
    rejects(
        None,
        "time,fx,fy,mx,my\n0,0,0,0,0\n0.1,NaN,0,0,0\n",
        &["loads.csv:3", "fx"],
    );
}

#[test]
fn non_increasing_time() {
    rejects(
        None,
        "time,fx,fy,mx,my\n0,0,0,0,0\n0.2,0,0,0,0\n0.1,0,0,0,0\n",
        &["loads.csv:4", "increasing"],
    );
}

#[test]
fn loads_beyond_capacity_fail_cleanly_in_a_pushover() {
    // Far beyond the soil's ultimate lateral capacity, static equilibrium does not exist:
    // the solve stops at the shared failure criterion (mudline displacement > 0.1 D), naming
    // the load factor, and writes nothing.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("curve.csv");
    let o = Command::new(env!("CARGO_BIN_EXE_fom-sim"))
        .args([
            "pushover", "--fx", "5e9", "--my", "0", "--steps", "4", "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && !out.exists(), "{err}");
    assert!(
        err.contains("load factor") && err.contains("0.1 D"),
        "{err}"
    );
}
