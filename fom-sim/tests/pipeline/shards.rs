//! Sharded dataset runs with the real FOM reproduce one unsharded run bit for bit.

use std::path::Path;

use crate::tree;

use fom_sim::dataset::{self, DatasetOptions, Manifest, Progress, Shard};
use fom_sim::loads;

/// Three presets of different kinds (production, production at an angle, storm), 20 s each,
/// so the test runs in about a second.
fn table() -> fom_sim::CaseTable {
    let mut t = loads::presets();
    t.cases
        .retain(|c| ["prod-11", "prod-13", "storm-50y"].contains(&c.name.as_str()));
    for c in &mut t.cases {
        c.params.duration = 20.0;
    }
    t
}

fn opts(dir: &Path, shard: Shard, jobs: usize) -> DatasetOptions {
    DatasetOptions {
        cases: table(),
        jobs: Some(jobs),
        shard,
        progress: Progress::Hidden,
        ..DatasetOptions::new(dir)
    }
}

#[test]
fn shards_on_separate_machines_plus_merge_equal_one_run() {
    let one = tempfile::tempdir().unwrap();
    let r = dataset::build(&opts(one.path(), Shard::default(), 2)).unwrap();
    let m = r.manifest.expect("an unsharded run writes the manifest");
    assert_eq!(
        m,
        Manifest::read(&one.path().join("manifest.json")).unwrap()
    );
    m.verify(one.path()).unwrap();
    assert_eq!(
        m.held_out().map(|c| c.name.as_str()).collect::<Vec<_>>(),
        ["prod-13"]
    );
    for c in &m.cases {
        assert_eq!((c.loads.rows, c.response.rows), (1001, 1001), "{}", c.name);
        assert_eq!((c.loads.dt, c.response.dt), (0.02, 0.02));
        let (l, resp) = c.read(one.path()).unwrap();
        assert_eq!(resp.nodes(), 31);
        // The response starts at rest (row 0 = t 0) and the pile head moves with the loads.
        assert!(resp.row(0).iter().all(|&x| x == 0.0));
        let x1 = resp.column("x1").unwrap();
        assert!(x1.iter().any(|&x| x.abs() > 1e-4), "{}", c.name);
        assert_eq!(l.len(), 1001);
    }

    // Each shard alone in its own folder (one thread), copied together, then merged.
    let merged = tempfile::tempdir().unwrap();
    for i in 0..3 {
        let d = tempfile::tempdir().unwrap();
        let r = dataset::build(&opts(d.path(), Shard { index: i, count: 3 }, 1)).unwrap();
        assert_eq!(r.computed.len(), 1);
        assert!(r.manifest.is_none());
        for (rel, bytes) in tree(d.path()) {
            let p = merged.path().join(rel);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, bytes).unwrap();
        }
    }
    dataset::merge(&opts(merged.path(), Shard::default(), 1)).unwrap();
    assert_eq!(tree(one.path()), tree(merged.path()));
}

#[test]
fn shards_into_one_shared_folder_equal_one_run() {
    let one = tempfile::tempdir().unwrap();
    dataset::build(&opts(one.path(), Shard::default(), 1)).unwrap();
    let shared = tempfile::tempdir().unwrap();
    let a = dataset::build(&opts(shared.path(), Shard { index: 1, count: 2 }, 2)).unwrap();
    assert!(a.manifest.is_none());
    let b = dataset::build(&opts(shared.path(), Shard { index: 0, count: 2 }, 2)).unwrap();
    assert!(b.manifest.is_some(), "the last shard writes the manifest");
    assert_eq!(tree(one.path()), tree(shared.path()));
}
