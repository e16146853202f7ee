//! The plain-text table of `rom-train evaluate`: per case one row per model, NMSE in percent.

use crate::baseline::loo::Fold;
use crate::config::EvalConfig;
use crate::evaluate::score::CaseEval;
use crate::evaluate::windows::WindowNmse;

/// A plain-text table of evaluations: per case a row for the free-running ROM, the
/// autoencoder alone, the decoder bound and each baseline (percent, the mean over DOFs), then
/// the model with the lowest steady-state NMSE among the ROM and the baselines, and the
/// share of the case's load samples outside the model's training envelope (when it has one).
pub fn table(evals: &[CaseEval], cfg: &EvalConfig) -> String {
    let mut s = format!(
        "NMSE, mean over DOFs (%): steady t >= {} s, transient t < {} s, after onset {} <= t < {} s\n",
        cfg.steady_from_s, cfg.transient_to_s, cfg.onset_s, cfg.transient_to_s
    );
    s += &format!(
        "{:<16} {:<36} {:>12} {:>12} {:>12}\n",
        "case", "model", "steady", "transient", "after onset"
    );
    for e in evals {
        let mut row = |model: &str, w: &WindowNmse| {
            s += &format!(
                "{:<16} {:<36} {:>12.6} {:>12.4} {:>12.6}\n",
                e.case,
                model,
                w.steady.mean_percent,
                w.transient.mean_percent,
                w.after_onset.mean_percent
            );
        };
        row("ROM (free run)", &e.rom);
        row("autoencoder alone", &e.autoencoder);
        row("decoder bound", &e.decoder_bound);
        for b in &e.baselines {
            row(&b.model, &b.nmse);
        }
        let (best, v) = e.winner();
        s += &format!("{:<16} best steady: {best} ({v:.6} %)", e.case);
        if let Some(f) = e.outside_envelope {
            s += &format!(
                "; outside the training envelope: {:.2} % of samples",
                100.0 * f
            );
        }
        s += "\n";
    }
    s
}

/// The leave-one-out table: per fold the left-out case and each baseline's NMSE on it, with
/// a line saying what was refitted.
pub fn loo_table(folds: &[Fold]) -> String {
    let mut s = String::from(
        "\nleave-one-out, baselines only (refitted per fold without the case; the ROM is not \
         retrained per fold):\n",
    );
    s += &format!(
        "{:<16} {:<36} {:>12} {:>12} {:>12}\n",
        "left out", "model", "steady", "transient", "after onset"
    );
    for f in folds {
        for b in &f.baselines {
            s += &format!(
                "{:<16} {:<36} {:>12.6} {:>12.4} {:>12.6}\n",
                f.case,
                b.model,
                b.nmse.steady.mean_percent,
                b.nmse.transient.mean_percent,
                b.nmse.after_onset.mean_percent
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::nmse::Nmse;
    use crate::evaluate::score::ModelScore;

    #[test]
    fn one_row_per_model_and_the_winner_per_case() {
        let w = |v: f64| Nmse {
            mean_percent: v,
            per_dof_percent: vec![Some(v)],
            start: 0,
            end: 1,
        };
        let windows = |v: f64| WindowNmse {
            steady: w(v),
            transient: w(10.0 * v),
            after_onset: w(2.0 * v),
        };
        let e = CaseEval {
            case: "prod-13".into(),
            rom: windows(0.036),
            autoencoder: windows(0.034),
            decoder_bound: windows(0.0002),
            predict_seconds: 0.1,
            predict_cpu_seconds: 0.1,
            duration_s: 500.0,
            baselines: vec![
                ModelScore {
                    model: "static cubic".into(),
                    nmse: windows(0.0027),
                },
                ModelScore {
                    model: "ARX".into(),
                    nmse: windows(0.5),
                },
            ],
            outside_envelope: None,
            steady_std_m: Vec::new(),
            rom_steady_offset_m: Vec::new(),
        };
        let rom_wins = CaseEval {
            case: "prod-11".into(),
            rom: windows(0.001),
            outside_envelope: Some(0.0312),
            ..e.clone()
        };
        let t = table(&[e, rom_wins], &EvalConfig::default());
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 2 + 2 * 6, "{t}");
        assert!(lines[0].contains("steady t >= 100 s"), "{t}");
        assert_eq!(
            lines[5].split_whitespace().collect::<Vec<_>>(),
            ["prod-13", "static", "cubic", "0.002700", "0.0270", "0.005400"]
        );
        assert!(
            lines[2].starts_with("prod-13") && lines[2].contains("0.036000"),
            "{t}"
        );
        assert!(
            lines[7].ends_with("best steady: static cubic (0.002700 %)"),
            "{t}"
        );
        assert!(
            lines[13].ends_with(
                "best steady: ROM (0.001000 %); outside the training envelope: 3.12 % of samples"
            ),
            "{t}"
        );
    }
}
