//! Generated training cases (`kind = "excite"`) and the out-of-distribution kinds go through
//! the dataset pipeline like the presets: real FOM, manifest, resume, shards, and the CLI.

use std::path::Path;

use crate::tree;
use std::process::Command;

use fom_sim::dataset::{self, DatasetOptions, Progress, Shard};
use fom_sim::loads::{self, CaseTable, LoadKind};

/// Two generated cases, one out-of-distribution case and one preset, short enough to run in
/// a few seconds with the real solver.
fn table() -> CaseTable {
    let mut cases = loads::generated_cases(2, 60.0, 1001);
    let mut ood = loads::find_ood("ood-steps").unwrap();
    ood.params.duration = 60.0;
    cases.push(ood);
    let mut p = loads::find_preset("prod-13").unwrap();
    p.params.duration = 20.0;
    cases.push(p);
    CaseTable { cases }
}

fn opts(dir: &Path, shard: Shard) -> DatasetOptions {
    DatasetOptions {
        cases: table(),
        jobs: Some(2),
        shard,
        progress: Progress::Hidden,
        ..DatasetOptions::new(dir)
    }
}

#[test]
fn generated_and_ood_cases_build_resume_and_shard_like_presets() {
    let one = tempfile::tempdir().unwrap();
    let r = dataset::build(&opts(one.path(), Shard::default())).unwrap();
    assert_eq!(r.computed.len(), 4);
    let m = r.manifest.expect("an unsharded run writes the manifest");
    m.verify(one.path()).unwrap();
    let kinds: Vec<LoadKind> = m
        .cases
        .iter()
        .map(|c| {
            c.params
                .as_ref()
                .expect("fom-sim records every case's parameters")
                .kind
        })
        .collect();
    assert_eq!(
        kinds,
        [
            LoadKind::Excite,
            LoadKind::Excite,
            LoadKind::Steps,
            LoadKind::Physical
        ]
    );
    assert_eq!(
        m.held_out().map(|c| c.name.as_str()).collect::<Vec<_>>(),
        ["ood-steps", "prod-13"]
    );
    // The loads in the folder are the generator's, and the FOM followed them: the pile head
    // moves, and the response has one row per load sample.
    for c in &m.cases {
        let (l, resp) = c.read(one.path()).unwrap();
        let params = c
            .params
            .as_ref()
            .expect("fom-sim records every case's parameters");
        let want = loads::generate(params).unwrap();
        assert_eq!(l.len(), want.len(), "{}", c.name);
        for j in (0..l.len()).step_by(97) {
            let (a, b) = (l.sample(j), want.sample(j));
            for i in 0..4 {
                // The CSV keeps 17 significant digits: a round trip, not an approximation.
                assert_eq!(a[i], b[i], "{} sample {j}", c.name);
            }
        }
        assert_eq!(resp.rows(), l.len());
        let x1 = resp.column("x1").unwrap();
        assert!(x1.iter().any(|&x| x.abs() > 1e-4), "{}", c.name);
    }
    // Physical cases are written without `kind`, so manifests of the presets are unchanged.
    let text = std::fs::read_to_string(one.path().join("manifest.json")).unwrap();
    assert_eq!(text.matches("\"kind\"").count(), 3);

    // Resume: everything is complete, nothing is recomputed.
    let again = dataset::build(&opts(one.path(), Shard::default())).unwrap();
    assert!(again.computed.is_empty());
    assert_eq!(again.skipped.len(), 4);

    // A changed generated case (another seed) is recomputed, the others are kept.
    let mut o = opts(one.path(), Shard::default());
    o.cases.cases[1].params.seed = 77;
    let changed = dataset::build(&o).unwrap();
    assert_eq!(changed.computed, ["gen-002"]);

    // Two shards into one folder give exactly the files of one run.
    let shared = tempfile::tempdir().unwrap();
    let a = dataset::build(&opts(shared.path(), Shard { index: 0, count: 2 })).unwrap();
    assert!(a.manifest.is_none());
    let b = dataset::build(&opts(shared.path(), Shard { index: 1, count: 2 })).unwrap();
    assert!(b.manifest.is_some());
    let fresh = tempfile::tempdir().unwrap();
    dataset::build(&opts(fresh.path(), Shard::default())).unwrap();
    assert_eq!(tree(fresh.path()), tree(shared.path()));
}

fn fom_sim(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_fom-sim"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run fom-sim")
}

#[test]
fn cli_writes_named_generated_and_ood_cases_and_lists_them_as_toml() {
    let d = tempfile::tempdir().unwrap();
    let ok = |args: &[&str]| {
        let o = fom_sim(args, d.path());
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        o
    };
    // `gen-003` is the third case of the default generated table: seed 1003.
    ok(&[
        "loads",
        "--case",
        "gen-003",
        "--duration",
        "40",
        "--out",
        "a.csv",
    ]);
    ok(&[
        "loads",
        "--kind",
        "excite",
        "--seed",
        "1003",
        "--duration",
        "40",
        "--out",
        "b.csv",
    ]);
    let read = |n: &str| std::fs::read(d.path().join(n)).unwrap();
    assert_eq!(read("a.csv"), read("b.csv"));
    ok(&[
        "loads",
        "--case",
        "ood-sweep",
        "--duration",
        "40",
        "--out",
        "c.csv",
    ]);
    let h = fom_sim::LoadHistory::read_csv(&d.path().join("c.csv")).unwrap();
    assert_eq!(h.len(), 2001);
    assert_eq!(h.sample(0), [0.0; 4]);

    // `cases --generated 3 --ood --toml` is a table that reads back as exactly those cases.
    let o = ok(&["cases", "--generated", "3", "--ood", "--toml"]);
    let text = String::from_utf8(o.stdout).unwrap();
    let t = CaseTable::parse(&text, Path::new("cases.toml")).unwrap();
    let mut want = loads::presets().cases;
    want.extend(loads::generated_cases(3, 500.0, 1001));
    want.extend(loads::ood_cases());
    assert_eq!(t.cases.len(), want.len());
    for (a, b) in t.cases.iter().zip(&want) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.held_out, b.held_out);
        assert_eq!(a.params, b.params.resolved(), "{}", a.name);
    }
    let o = ok(&["cases", "--generated", "2"]);
    let listing = String::from_utf8(o.stdout).unwrap();
    assert!(listing.contains("gen-002") && listing.contains("excite"));

    // A synthetic kind too short for its recipe is refused, naming the field; nothing written.
    let o = fom_sim(
        &[
            "loads",
            "--kind",
            "excite",
            "--duration",
            "5",
            "--out",
            "x.csv",
        ],
        d.path(),
    );
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("duration"));
    assert!(!d.path().join("x.csv").exists());
    let o = fom_sim(&["loads", "--case", "gen-0", "--out", "x.csv"], d.path());
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("gen-001"));
}
