//! Datasets: refusal of bad ones with the reason, directory round trips with checksums, and
//! fom-sim's preset dataset read back as fom-sim wrote it.

use rom_train::data::source::{load, Source};
use rom_train::pipeline;
use rom_train::{fit, Case, Checkpoints, Dataset, Progress, Tensor};

use crate::{quiet_options, small};

#[test]
fn bad_datasets_are_rejected_with_the_reason() {
    let (ds, cfg) = small();
    let mut nan = ds.clone();
    nan.train[1].response.set(3, 17, f64::NAN);
    let e = fit(&cfg, &nan.train, None, &Checkpoints::Off, Progress::Hide).unwrap_err();
    assert!(
        e.to_string()
            .contains("non-finite value in response at step 17"),
        "{e}"
    );

    let mut short = ds.clone();
    let c = &mut short.train[0];
    c.response = Tensor::from_fn(c.response.rows(), 10, |i, j| c.response.get(i, j));
    let e = short.validate().unwrap_err();
    assert!(
        e.to_string().contains("load steps but 10 response steps"),
        "{e}"
    );

    let mut chans = ds.clone();
    chans.train[2].loads = Tensor::zeros(3, chans.train[2].steps());
    let e = chans.validate().unwrap_err();
    assert!(e.to_string().contains("3 load channels, expected 4"), "{e}");

    let mut empty = ds.clone();
    let c = &mut empty.train[0];
    c.loads = Tensor::zeros(4, 0);
    c.response = Tensor::zeros(c.response.rows(), 0);
    let e = empty.validate().unwrap_err();
    assert!(e.to_string().contains("empty case"), "{e}");

    let mut dofs = ds.clone();
    dofs.test[0].response = Tensor::zeros(4, dofs.test[0].steps());
    dofs.test[0].dof_names = fom_sim::displacement_columns(2);
    let e = dofs.validate().unwrap_err();
    assert!(e.to_string().contains("has 4 DOFs"), "{e}");

    let none = Dataset {
        train: vec![],
        test: ds.test.clone(),
        model: None,
    };
    assert!(none
        .validate()
        .unwrap_err()
        .to_string()
        .contains("no training cases"));

    // A held-out case too short for the steady-state window is refused before training,
    // and nothing is written.
    let mut brief = cfg.clone();
    let duration = (ds.test[0].steps() - 1) as f64 * ds.test[0].dt;
    brief.eval.steady_from_s = duration;
    let dir = tempfile::tempdir().unwrap();
    let opts = quiet_options();
    let out = dir.path().join("out");
    let e = pipeline::run(&brief, &ds, &out, &opts).unwrap_err();
    assert!(e.to_string().contains("eval.steady_from_s"), "{e}");
    assert!(!out.exists());
}

#[test]
fn a_dataset_directory_round_trips_and_checksums_are_verified() {
    let (ds, _) = small();
    let dir = tempfile::tempdir().unwrap();
    ds.write_dir(dir.path()).unwrap();
    let back = Dataset::read_dir(dir.path()).unwrap();
    assert_eq!(back.train.len(), ds.train.len());
    assert_eq!(back.test[0].name, ds.test[0].name);
    // CSV round trip of displacements is exact to printing precision (shortest repr).
    assert_eq!(back.test[0].response, ds.test[0].response);
    // Tamper with one file: the checksum catches it.
    let p = dir.path().join(&ds.train[0].name).join("loads.csv");
    let mut text = std::fs::read_to_string(&p).unwrap();
    let last = text.lines().last().unwrap().to_string();
    text.push_str(&last);
    std::fs::write(&p, text).unwrap();
    let e = Dataset::read_dir(dir.path()).unwrap_err();
    assert!(e.to_string().contains("SHA-256"), "{e}");
}

#[test]
fn the_fom_dataset_is_fom_sims_presets_read_back_exactly() {
    // fom-sim's builder with its real solver on the twelve presets, shortened to 20 s
    // (1001 samples each) so the test takes seconds.
    let root = tempfile::tempdir().unwrap();
    let mut opts = fom_sim::DatasetOptions {
        jobs: Some(2),
        progress: fom_sim::dataset::Progress::Hidden,
        ..fom_sim::DatasetOptions::new(root.path().join("dataset"))
    };
    for c in &mut opts.cases.cases {
        c.params.duration = 20.0;
    }
    let loaded = load(&Source::Fom(Box::new(opts.clone())), 0).unwrap();
    let (ds, desc, fom_wall) = (loaded.dataset, loaded.description, loaded.fom_seconds);
    assert!(fom_wall.is_some_and(|t| t > 0.0), "{fom_wall:?}");
    assert!(desc.contains("12 load cases of 20 s"), "{desc}");
    let presets = fom_sim::loads::presets();
    let train: Vec<&str> = ds.train.iter().map(|c| c.name.as_str()).collect();
    let expect: Vec<&str> = presets
        .cases
        .iter()
        .filter(|c| !c.held_out)
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(train, expect);
    assert_eq!(ds.test.len(), 1);
    assert_eq!(ds.test[0].name, "prod-13");

    // Against fom-sim's plain reader (no checks, no conversion): the same numbers.
    let dir = &opts.out.clone();
    let theirs = fom_sim::Manifest::read(&dir.join("manifest.json")).unwrap();
    assert_eq!(theirs.cases.len(), 12);
    for entry in &theirs.cases {
        assert_eq!(entry.held_out, entry.name == "prod-13");
        let (l, r) = entry.read(dir).unwrap();
        let direct = Case::from_fom(&entry.name, &l, &r).unwrap();
        let ours = ds
            .train
            .iter()
            .chain(&ds.test)
            .find(|c| c.name == entry.name)
            .unwrap();
        assert_eq!(ours, &direct);
        assert_eq!((ours.steps(), ours.response.rows()), (1001, 62));
    }
    let text = std::fs::read_to_string(dir.join("manifest.json")).unwrap();

    // A second build reuses every case (the files are not rewritten; the solver is
    // deterministic, so only their modification time would tell).
    let stamp = || {
        std::fs::metadata(dir.join("prod-05/response.csv"))
            .and_then(|m| m.modified())
            .unwrap()
    };
    let before = stamp();
    let again = load(&Source::Fom(Box::new(opts)), 0).unwrap().dataset;
    assert_eq!(stamp(), before);
    assert_eq!(again.test[0], ds.test[0]);

    // A field the format does not have is refused, naming it.
    let bad = text.replacen("\"format\"", "\"extra\": 1, \"format\"", 1);
    std::fs::write(dir.join("manifest.json"), bad).unwrap();
    let e = Dataset::read_dir(dir).unwrap_err();
    assert!(e.to_string().contains("unknown field `extra`"), "{e}");
}
