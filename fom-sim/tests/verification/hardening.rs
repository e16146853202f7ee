//! Hostile input and concurrency through the command line: oversized files, absurd sizes,
//! outputs that would overwrite inputs, reserved names, leftovers of killed runs. Each gives
//! a clear error (exit code 1) and leaves no output or partial file.

use std::path::Path;
use std::process::{Command, Output};

fn fom_sim(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fom-sim"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn simulate(dir: &Path, loads: &str) -> Output {
    fom_sim(
        dir,
        &["simulate", "--loads", loads, "--out", "r.csv", "--quiet"],
    )
}

#[test]
fn a_huge_file_of_nul_bytes_is_refused_with_a_short_message() {
    // 2 GiB, sparse: no disk space used. Before, it was read whole (6.3 GB RSS) and echoed
    // in full into the error.
    let dir = tempfile::tempdir().unwrap();
    let f = std::fs::File::create(dir.path().join("l.csv")).unwrap();
    f.set_len(2 << 30).unwrap();
    let o = simulate(dir.path(), "l.csv");
    let err = stderr(&o);
    assert!(!o.status.success(), "{err}");
    assert!(
        err.contains("l.csv:1") && err.contains("line longer than"),
        "{err}"
    );
    assert!(err.len() < 400, "short message, got {} bytes", err.len());
    assert_eq!(names(dir.path()), ["l.csv"]);
    // Bigger than the file limit: refused before reading.
    f.set_len(3 << 30).unwrap();
    let o = simulate(dir.path(), "l.csv");
    assert!(stderr(&o).contains("larger than"), "{}", stderr(&o));
}

#[test]
fn a_long_cell_is_quoted_as_an_excerpt() {
    let dir = tempfile::tempdir().unwrap();
    let cell = "9".repeat(100_000);
    std::fs::write(
        dir.path().join("l.csv"),
        format!("time,fx,fy,mx,my\n0,0,0,0,0\n1,{cell}x,0,0,0\n"),
    )
    .unwrap();
    let o = simulate(dir.path(), "l.csv");
    let err = stderr(&o);
    assert!(
        !o.status.success() && err.contains("l.csv:3") && err.contains("`fx`"),
        "{err}"
    );
    assert!(err.len() < 400, "{err}");
}

#[test]
fn absurd_element_counts_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("l.csv"),
        "time,fx,fy,mx,my\n0,0,0,0,0\n1,1e6,0,0,0\n",
    )
    .unwrap();
    for n in ["1000000000", "9223372036854775807"] {
        std::fs::write(
            dir.path().join("m.toml"),
            format!("[pile]\nelements = {n}\n"),
        )
        .unwrap();
        let o = fom_sim(
            dir.path(),
            &[
                "simulate", "--model", "m.toml", "--loads", "l.csv", "--out", "r.csv",
            ],
        );
        let err = stderr(&o);
        assert!(o.status.code() == Some(1), "{n}: {err}");
        assert!(
            err.contains("`pile.elements`") && err.contains("at most"),
            "{err}"
        );
        assert!(!dir.path().join("r.csv").exists());
    }
}

#[test]
fn absurd_durations_are_refused_without_leaving_a_folder() {
    let dir = tempfile::tempdir().unwrap();
    let o = fom_sim(
        dir.path(),
        &["loads", "--duration", "1e12", "--out", "l.csv"],
    );
    let err = stderr(&o);
    assert!(o.status.code() == Some(1), "{err}");
    assert!(
        err.contains("`duration`") && err.contains("samples"),
        "{err}"
    );
    std::fs::write(
        dir.path().join("cases.toml"),
        "[[case]]\nname = \"long\"\nduration = 1e12\n",
    )
    .unwrap();
    let o = fom_sim(
        dir.path(),
        &["dataset", "--cases", "cases.toml", "--out", "ds", "--quiet"],
    );
    let err = stderr(&o);
    assert!(o.status.code() == Some(1), "{err}");
    assert!(err.contains("duration"), "{err}");
    assert_eq!(names(dir.path()), ["cases.toml"]);
    // A load file spanning 1e12 s: refused before allocating the response.
    std::fs::write(
        dir.path().join("l.csv"),
        "time,fx,fy,mx,my\n0,0,0,0,0\n1e12,0,0,0,0\n",
    )
    .unwrap();
    let o = simulate(dir.path(), "l.csv");
    let err = stderr(&o);
    assert!(
        o.status.code() == Some(1) && err.contains("at most"),
        "{err}"
    );
}

#[test]
fn outputs_never_overwrite_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let loads = "time,fx,fy,mx,my\n0,0,0,0,0\n0.1,1e6,0,0,0\n";
    std::fs::write(dir.path().join("l.csv"), loads).unwrap();
    let o = fom_sim(
        dir.path(),
        &[
            "simulate", "--loads", "l.csv", "--out", "./l.csv", "--quiet",
        ],
    );
    assert!(
        o.status.code() == Some(1) && stderr(&o).contains("input"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("l.csv")).unwrap(),
        loads
    );
    std::fs::write(dir.path().join("m.toml"), "").unwrap();
    let o = fom_sim(
        dir.path(),
        &[
            "pushover", "--model", "m.toml", "--out", "m.toml", "--steps", "2",
        ],
    );
    assert!(o.status.code() == Some(1), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(dir.path().join("m.toml")).unwrap(),
        ""
    );
    let o = fom_sim(dir.path(), &["loads", "--from", "l.csv", "--out", "l.csv"]);
    assert!(o.status.code() == Some(1), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(dir.path().join("l.csv")).unwrap(),
        loads
    );
}

#[test]
fn a_case_named_like_the_manifest_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("cases.toml"),
        "[[case]]\nname = \"manifest.json\"\nduration = 20.0\n",
    )
    .unwrap();
    let o = fom_sim(
        dir.path(),
        &["dataset", "--cases", "cases.toml", "--out", "ds", "--quiet"],
    );
    let err = stderr(&o);
    assert!(o.status.code() == Some(1), "{err}");
    assert!(
        err.contains("manifest.json") && err.contains("reserved"),
        "{err}"
    );
    assert!(!dir.path().join("ds").exists());
}

#[test]
fn extra_columns_hold_anything_and_a_bom_is_stripped() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("l.csv"),
        "\u{feff}time,note,fx,fy,mx,my,empty\n0,start of run,0,0,0,0,\n0.1,gust,1e6,0,0,0,\n",
    )
    .unwrap();
    let o = simulate(dir.path(), "l.csv");
    assert!(o.status.success(), "{}", stderr(&o));
    let r = std::fs::read_to_string(dir.path().join("r.csv")).unwrap();
    assert!(r.starts_with("time,x1,"), "{}", &r[..20]);
}
