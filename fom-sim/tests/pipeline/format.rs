//! The dataset folder format on its own: cases written by `write_case` for data that did not
//! come from a load case or the FOM (no parameters, no model), read back and verified, and
//! every kind of mismatch between files and manifest refused with the file named.

use std::path::Path;

use fom_sim::dataset::{write_case, write_manifest, CaseEntry, Manifest, MANIFEST};
use fom_sim::{displacement_columns, LoadHistory, Response};

/// A case of `n` samples at 0.02 s on 2 nodes, loads and displacements ramping with k.
fn case(n: usize) -> (LoadHistory, Response) {
    let mut loads = LoadHistory::zeros(n, 0.02);
    for k in 0..n {
        loads.fx[k] = 1e5 * k as f64;
        loads.my[k] = -3e6 * k as f64;
    }
    let response = Response {
        time: loads.time.clone(),
        columns: displacement_columns(2),
        values: (0..n * 4).map(|i| 1e-4 * i as f64).collect(),
    };
    (loads, response)
}

fn write(dir: &Path) -> Manifest {
    let (l1, r1) = case(11);
    let (l2, r2) = case(7);
    let a = write_case(dir, "first", false, None, &l1, &r1).unwrap();
    let b = write_case(dir, "second", true, None, &l2, &r2).unwrap();
    write_manifest(dir, None, vec![a, b]).unwrap()
}

#[test]
fn a_dataset_without_parameters_or_model_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let m = write(dir.path());
    // The optional fields are left out of the file, not written as null.
    let text = std::fs::read_to_string(dir.path().join(MANIFEST)).unwrap();
    assert!(
        !text.contains("\"model\"") && !text.contains("\"params\""),
        "{text}"
    );
    let back = Manifest::read(&dir.path().join(MANIFEST)).unwrap();
    assert_eq!(back, m);
    back.verify(dir.path()).unwrap();
    assert_eq!(
        back.held_out().map(|c| c.name.as_str()).collect::<Vec<_>>(),
        ["second"]
    );
    let e: &CaseEntry = &back.cases[0];
    assert_eq!((e.loads.rows, e.response.rows, e.loads.dt), (11, 11, 0.02));
    let (l, r) = e.read_verified(dir.path()).unwrap();
    let (l0, r0) = case(11);
    assert_eq!((l, r), (l0, r0));
}

#[test]
fn mismatches_between_files_and_manifest_are_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let m = write(dir.path());
    let entry = &m.cases[0];
    let loads = dir.path().join(&entry.loads.path);

    // A file changed after the manifest was written: its hash no longer matches.
    let original = std::fs::read(&loads).unwrap();
    let mut tampered = original.clone();
    tampered.extend_from_slice(b"0.22,0,0,0,0\n");
    std::fs::write(&loads, &tampered).unwrap();
    let e = entry.read_verified(dir.path()).unwrap_err().to_string();
    assert!(
        e.contains("first/loads.csv") && e.contains("SHA-256"),
        "{e}"
    );
    assert!(m.verify(dir.path()).is_err());
    std::fs::write(&loads, &original).unwrap();

    // An entry whose row count or interval disagrees with the (intact) file.
    let mut rows = entry.clone();
    rows.response.rows = 12;
    let e = rows.read_verified(dir.path()).unwrap_err().to_string();
    assert!(
        e.contains("first/response.csv") && e.contains("11 rows, the manifest says 12"),
        "{e}"
    );
    let mut dt = entry.clone();
    dt.loads.dt = 0.01;
    let e = dt.read_verified(dir.path()).unwrap_err().to_string();
    assert!(
        e.contains("first/loads.csv") && e.contains("the manifest says 0.01 s"),
        "{e}"
    );
    entry.read_verified(dir.path()).unwrap();
}
