//! The baselines in the pipeline: fitted on the training cases, saved next to the model,
//! scored beside the ROM on every held-out case, in `metrics.json`, `report.md` and the
//! headline.

use rom_train::baseline::Baseline;
use rom_train::data::synthetic::{self, SyntheticSpec};
use rom_train::evaluate::windows::window_nmse;
use rom_train::pipeline::{self, files};
use rom_train::report::markdown::headline;
use rom_train::report::metrics::Metrics;
use rom_train::Predictor;

use crate::{quiet_options, small};

#[test]
fn baselines_stand_beside_the_rom_on_every_held_out_case() {
    let (mut ds, cfg) = small();
    // A second held-out case: another realisation of the same system, never trained on.
    let spec = SyntheticSpec {
        nodes: 6,
        cases: 4,
        duration_s: 80.0,
        dt_s: 0.02,
    };
    let mut other = synthetic::dataset(&spec, 99).test.remove(0);
    other.name = "other-realisation".into();
    ds.test.push(other);
    let dir = tempfile::tempdir().unwrap();
    let m = pipeline::run(&cfg, &ds, dir.path(), &quiet_options()).unwrap();
    // What the run wrote is what it returned.
    let written: Metrics =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join(files::METRICS)).unwrap())
            .unwrap();
    assert_eq!(written.held_out, m.held_out);
    assert_eq!(written.other_held_out, m.other_held_out);
    assert_eq!(m.other_held_out.len(), 1);
    assert_eq!(m.other_held_out[0].case, "other-realisation");

    let saved: Vec<Baseline> = files::BASELINES
        .iter()
        .map(|f| Baseline::load(&dir.path().join(f)).unwrap())
        .collect();
    let labels: Vec<String> = saved.iter().map(Predictor::label).collect();
    assert_eq!(labels[0], "static cubic");
    assert!(labels[1].starts_with("ARX("), "{labels:?}");
    for (case, eval) in ds
        .test
        .iter()
        .zip(std::iter::once(&written.held_out).chain(&written.other_held_out))
    {
        assert_eq!(eval.case, case.name);
        let got: Vec<&str> = eval.baselines.iter().map(|b| b.model.as_str()).collect();
        assert_eq!(got, labels.iter().map(String::as_str).collect::<Vec<_>>());
        // Each baseline's recorded NMSE is the NMSE of its saved model's prediction, recomputed
        // here from the prediction and the true response (same windows, same function as the
        // ROM's): exact, since the saved model predicts bit for bit as the fitted one.
        for (b, row) in saved.iter().zip(&eval.baselines) {
            let pred = b.predict(&case.loads).unwrap();
            let want = window_nmse(&cfg.eval, &case.response, &pred, case.dt);
            assert_eq!(row.nmse, want, "{} on {}", row.model, case.name);
            assert!(want.steady.mean_percent.is_finite());
        }
    }
    // The report and the headline name the baselines and the winner.
    let report = std::fs::read_to_string(dir.path().join(files::REPORT)).unwrap();
    let (best, _) = m.held_out.winner();
    assert!(report.contains(&format!("**{best}**")), "{report}");
    assert!(report.contains("baseline: static cubic"), "{report}");
    assert!(report.contains("| other-realisation |"), "{report}");
    let h = headline(&m);
    assert!(
        h.contains(&format!("best on `{}`: {best}", m.held_out.case)),
        "{h}"
    );
    assert!(h.contains("other held-out cases: ROM best on"), "{h}");
}
