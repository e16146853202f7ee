//! Physical failure of the soil–pile system: loads beyond the lateral capacity stop both the
//! dynamic and the static solver at the same criterion (mudline displacement > 0.1 D), with
//! exit code 1, the time or load factor named, and no output file.

use std::process::Command;

fn fom_sim(dir: &std::path::Path, args: &[&str]) -> (bool, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_fom-sim"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn constant_loads_beyond_capacity_fail_in_simulate() {
    // 1e8 N is about 20x the default pile's lateral capacity; 1e12 N reached 34 846 km before.
    for fx in ["1e8", "1e9", "1e12"] {
        let dir = tempfile::tempdir().unwrap();
        let loads = format!("time,fx,fy,mx,my\n0,{fx},0,0,0\n5,{fx},0,0,0\n");
        std::fs::write(dir.path().join("l.csv"), loads).unwrap();
        let (ok, err) = fom_sim(
            dir.path(),
            &["simulate", "--loads", "l.csv", "--out", "r.csv", "--quiet"],
        );
        assert!(!ok, "{fx}: {err}");
        assert!(
            err.contains("soil-pile failure at t = ") && err.contains("0.1 D = 0.9500 m"),
            "{fx}: {err}"
        );
        assert!(!dir.path().join("r.csv").exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "litter");
    }
}

#[test]
fn service_loads_stay_below_the_limit() {
    // The benchmark's mean operational load (2 MN, 150 MN·m) is far from failure.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("l.csv"),
        "time,fx,fy,mx,my\n0,0,0,0,0\n2,2e6,0,0,1.5e8\n3,2e6,0,0,1.5e8\n",
    )
    .unwrap();
    let (ok, err) = fom_sim(
        dir.path(),
        &["simulate", "--loads", "l.csv", "--out", "r.csv", "--quiet"],
    );
    assert!(ok, "{err}");
}

#[test]
fn pushover_and_simulate_share_the_criterion() {
    let dir = tempfile::tempdir().unwrap();
    let (ok, err) = fom_sim(
        dir.path(),
        &[
            "pushover", "--fx", "1e8", "--my", "0", "--steps", "10", "--out", "c.csv",
        ],
    );
    assert!(!ok && !dir.path().join("c.csv").exists(), "{err}");
    assert!(
        err.contains("soil-pile failure at load factor") && err.contains("0.1 D = 0.9500 m"),
        "{err}"
    );
}

#[test]
fn a_pile_without_soil_resistance_is_refused_before_running() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("l.csv"),
        "time,fx,fy,mx,my\n0,0,0,0,0\n1,1e6,0,0,0\n",
    )
    .unwrap();
    for py in [
        "{ type = \"table\", depths = [0.0], y = [0.1], p = [[0.0]] }",
        "{ type = \"linear\", modulus = 0.0 }",
    ] {
        std::fs::write(
            dir.path().join("m.toml"),
            format!("[pile]\nelements = 1\n[[soil.layers]]\ntop = 0.0\nbottom = 30.0\npy = {py}\n"),
        )
        .unwrap();
        let (ok, err) = fom_sim(
            dir.path(),
            &[
                "simulate", "--model", "m.toml", "--loads", "l.csv", "--out", "r.csv", "--quiet",
            ],
        );
        assert!(!ok && !dir.path().join("r.csv").exists(), "{err}");
        assert!(
            err.contains("m.toml") && err.contains("`soil.layers`") && err.contains("rigid body"),
            "{err}"
        );
    }
}
