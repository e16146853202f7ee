//! The plain-text table of `rom-train evaluate`: one row per case, NMSE in percent.

use crate::config::EvalConfig;
use crate::evaluate::score::CaseEval;

/// A plain-text table of evaluations, one row per case (percent, the mean over DOFs).
pub fn table(evals: &[CaseEval], cfg: &EvalConfig) -> String {
    let mut s = format!(
        "NMSE, mean over DOFs (%): steady t >= {} s, transient t < {} s, after onset {} <= t < {} s\n",
        cfg.steady_from_s, cfg.transient_to_s, cfg.onset_s, cfg.transient_to_s
    );
    s += &format!(
        "{:<16} {:>12} {:>12} {:>12} {:>14} {:>14} {:>14}\n",
        "case",
        "ROM steady",
        "AE steady",
        "bound steady",
        "ROM transient",
        "AE transient",
        "ROM after onset"
    );
    for e in evals {
        s += &format!(
            "{:<16} {:>12.5} {:>12.5} {:>12.6} {:>14.4} {:>14.4} {:>14.5}\n",
            e.case,
            e.rom.steady.mean_percent,
            e.autoencoder.steady.mean_percent,
            e.decoder_bound.steady.mean_percent,
            e.rom.transient.mean_percent,
            e.autoencoder.transient.mean_percent,
            e.rom.after_onset.mean_percent
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::nmse::Nmse;
    use crate::evaluate::windows::WindowNmse;

    #[test]
    fn one_row_per_case_with_its_figures() {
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
        };
        let t = table(
            &[
                e.clone(),
                CaseEval {
                    case: "prod-11".into(),
                    ..e
                },
            ],
            &EvalConfig::default(),
        );
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 4, "{t}");
        assert!(lines[0].contains("steady t >= 100 s"), "{t}");
        let row: Vec<&str> = lines[2].split_whitespace().collect();
        assert_eq!(
            row,
            ["prod-13", "0.03600", "0.03400", "0.000200", "0.3600", "0.3400", "0.07200"]
        );
        assert!(lines[3].starts_with("prod-11"), "{t}");
    }
}
