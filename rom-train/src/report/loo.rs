//! The schema of the ROM's leave-one-out over the presets (`loo.json`: per fold the retrained
//! ROM's, the autoencoder's and every baseline's NMSE on the left-out preset, with what the
//! fold trained on and what it cost) and its Markdown table (`loo.md`). [`crate::loo`] fills
//! it.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use crate::evaluate::score::CaseEval;
use crate::evaluate::windows::WindowNmse;
use crate::report::markdown::pct;

/// Format tag of `loo.json` and of each fold's `fold.json`.
pub const LOO_FORMAT: &str = "ssi-rom-loo";

/// What training one fold's ROM cost (from [`crate::train::fit::TrainSummary`]; a fold
/// resumed from its checkpoints counts only the epochs of the process that finished it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FoldCost {
    /// Autoencoder stage, wall time (s).
    pub ae_seconds: f64,
    /// Autoencoder stage, on-CPU time (s).
    pub ae_cpu_seconds: f64,
    /// LSTM stage, wall time (s).
    pub lstm_seconds: f64,
    /// LSTM stage, on-CPU time (s).
    pub lstm_cpu_seconds: f64,
    /// Epoch (0-based) whose autoencoder is used.
    pub ae_best_epoch: usize,
    /// Epoch (0-based) whose LSTM is used.
    pub lstm_best_epoch: usize,
    /// The whole fold (training, baselines, scoring), wall time (s).
    pub fold_seconds: f64,
    /// The same, on-CPU time (s).
    pub fold_cpu_seconds: f64,
}

/// One fold: the preset left out, what was trained without it and the scores on it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RomFold {
    /// [`LOO_FORMAT`].
    pub format: String,
    /// The preset left out of training and scored.
    pub case: String,
    /// SHA-256 of the configuration, the left-out case and the training cases (names and
    /// data): a fold on disk is reused only under the same fingerprint.
    pub fingerprint: String,
    /// Number of training cases of the fold (the ROM's and the baselines' alike).
    pub train_case_count: usize,
    /// Their names.
    pub train_cases: Vec<String>,
    /// The fold's ROM on the left-out case (free run, autoencoder alone, decoder bound), with
    /// the baselines fitted on the same training cases in `baselines`.
    pub eval: CaseEval,
    /// Training cost.
    pub cost: FoldCost,
}

/// One model's steady-state NMSE over the folds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelSummary {
    /// Model label (`ROM (free run)`, `autoencoder alone`, or a baseline's label).
    pub model: String,
    /// Mean over the folds (%).
    pub mean_percent: f64,
    /// Median over the folds (%).
    pub median_percent: f64,
    /// Largest over the folds (%).
    pub worst_percent: f64,
    /// The fold of the largest.
    pub worst_case: String,
    /// Folds on which this model has the lowest steady-state NMSE among the ROM and the
    /// baselines ([`CaseEval::winner`]; the autoencoder alone and the decoder bound do not
    /// compete, they need the true response).
    pub wins: usize,
}

/// `loo.json`: every fold run so far, in the order of the requested folds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LooReport {
    /// [`LOO_FORMAT`].
    pub format: String,
    /// The dataset directory.
    pub data_source: String,
    /// The configuration every fold trained with (TOML, all defaults spelled out).
    pub config: String,
    /// The folds requested.
    pub requested: Vec<String>,
    /// The folds finished, in the order of `requested`.
    pub folds: Vec<RomFold>,
    /// Steady-state NMSE over the finished folds: the ROM, the autoencoder alone, the decoder
    /// bound, then each baseline.
    pub summary: Vec<ModelSummary>,
}

/// Label of the ROM's row (as [`crate::report::table::table`] names it).
pub const ROM: &str = "ROM (free run)";
/// Label of the autoencoder's row.
pub const AUTOENCODER: &str = "autoencoder alone";
/// Label of the decoder bound's row.
pub const DECODER_BOUND: &str = "decoder bound";

/// Whether `model` competes for the lowest NMSE: the autoencoder alone and the decoder bound
/// do not, they need the true response.
fn competes(model: &str) -> bool {
    model != AUTOENCODER && model != DECODER_BOUND
}

/// The models of a fold with their NMSE: the ROM, the autoencoder alone, the decoder bound,
/// each baseline.
fn models(e: &CaseEval) -> Vec<(&str, &WindowNmse)> {
    let mut m = vec![
        (ROM, &e.rom),
        (AUTOENCODER, &e.autoencoder),
        (DECODER_BOUND, &e.decoder_bound),
    ];
    m.extend(e.baselines.iter().map(|b| (b.model.as_str(), &b.nmse)));
    m
}

/// The winner's label as a summary names it (`ROM` → [`ROM`]).
fn winner(e: &CaseEval) -> &str {
    match e.winner().0 {
        "ROM" => ROM,
        other => other,
    }
}

/// Mean, median and worst steady-state NMSE per model over `folds`, and its wins. The models
/// are those of the first fold; a fold lacking one is skipped for it.
pub fn summarise(folds: &[RomFold]) -> Vec<ModelSummary> {
    let Some(first) = folds.first() else {
        return Vec::new();
    };
    models(&first.eval)
        .iter()
        .map(|(name, _)| {
            let mut vals: Vec<(f64, &str)> = folds
                .iter()
                .filter_map(|f| {
                    models(&f.eval)
                        .iter()
                        .find(|(n, _)| n == name)
                        .map(|(_, w)| (w.steady.mean_percent, f.case.as_str()))
                })
                .collect();
            let n = vals.len().max(1) as f64;
            let mean = vals.iter().map(|v| v.0).sum::<f64>() / n;
            let worst =
                vals.iter().copied().fold(
                    (f64::NEG_INFINITY, ""),
                    |a, b| if b.0 > a.0 { b } else { a },
                );
            vals.sort_by(|a, b| a.0.total_cmp(&b.0));
            let median = match vals.len() {
                0 => f64::NAN,
                k if k % 2 == 1 => vals[k / 2].0,
                k => 0.5 * (vals[k / 2 - 1].0 + vals[k / 2].0),
            };
            ModelSummary {
                model: (*name).to_string(),
                mean_percent: mean,
                median_percent: median,
                worst_percent: worst.0,
                worst_case: worst.1.to_string(),
                wins: folds.iter().filter(|f| winner(&f.eval) == *name).count(),
            }
        })
        .collect()
}

/// `loo.md`: per fold the steady-state NMSE of each model and the winner, then the mean,
/// median and worst over the folds; then the same for the transient after its onset.
pub fn markdown(r: &LooReport) -> String {
    let mut s = String::from("# Leave-one-out over the presets\n\n");
    let _ = writeln!(
        s,
        "Data: {}. Each fold trains the whole ROM (autoencoder + LSTM, the same configuration \
         and seed) and fits the baselines on the same cases, all but the left-out preset, and \
         scores the left-out preset. Folds finished: {} of {}.\n",
        r.data_source,
        r.folds.len(),
        r.requested.len()
    );
    let Some(first) = r.folds.first() else {
        return s;
    };
    let names: Vec<&str> = models(&first.eval).iter().map(|(n, _)| *n).collect();
    let header = |s: &mut String, title: &str| {
        let _ = writeln!(s, "## {title}\n");
        let _ = writeln!(
            s,
            "| left out | training cases | {} | lowest (ROM vs baselines) |",
            names.join(" | ")
        );
        let _ = writeln!(s, "|---|---|{}---|", "---|".repeat(names.len()));
    };
    let cell = |f: &RomFold, name: &str, pick: fn(&WindowNmse) -> f64| {
        models(&f.eval)
            .iter()
            .find(|(n, _)| *n == name)
            .map_or_else(|| "–".to_string(), |(_, w)| pct(pick(w)))
    };
    header(&mut s, "Steady state: NMSE, mean over the DOFs");
    for f in &r.folds {
        let cells: Vec<String> = names
            .iter()
            .map(|n| cell(f, n, |w| w.steady.mean_percent))
            .collect();
        let _ = writeln!(
            s,
            "| `{}` | {} | {} | {} |",
            f.case,
            f.train_case_count,
            cells.join(" | "),
            winner(&f.eval)
        );
    }
    let row = |s: &mut String, label: &str, pick: &dyn Fn(&ModelSummary) -> String| {
        let cells: Vec<String> = names
            .iter()
            .map(|n| {
                r.summary
                    .iter()
                    .find(|m| m.model == *n)
                    .map_or_else(|| "–".to_string(), pick)
            })
            .collect();
        let _ = writeln!(s, "| **{label}** | | {} | |", cells.join(" | "));
    };
    row(&mut s, "mean", &|m| pct(m.mean_percent));
    row(&mut s, "median", &|m| pct(m.median_percent));
    row(&mut s, "worst", &|m| {
        format!("{} (`{}`)", pct(m.worst_percent), m.worst_case)
    });
    row(&mut s, "lowest on", &|m| {
        if !competes(&m.model) {
            "–".to_string()
        } else {
            format!("{} of {}", m.wins, r.folds.len())
        }
    });
    s += "\n";
    header(
        &mut s,
        "Transient after its onset: NMSE, mean over the DOFs",
    );
    for f in &r.folds {
        let cells: Vec<String> = names
            .iter()
            .map(|n| cell(f, n, |w| w.after_onset.mean_percent))
            .collect();
        let lowest = models(&f.eval)
            .into_iter()
            .filter(|(n, _)| competes(n))
            .min_by(|a, b| {
                a.1.after_onset
                    .mean_percent
                    .total_cmp(&b.1.after_onset.mean_percent)
            })
            .map_or("–", |(n, _)| n);
        let _ = writeln!(
            s,
            "| `{}` | {} | {} | {lowest} |",
            f.case,
            f.train_case_count,
            cells.join(" | ")
        );
    }
    s += "\n";
    let cost: (f64, f64) = r.folds.iter().fold((0.0, 0.0), |a, f| {
        (a.0 + f.cost.fold_seconds, a.1 + f.cost.fold_cpu_seconds)
    });
    let _ = writeln!(
        s,
        "Cost of the folds (as recorded when each finished): {:.0} s wall, {:.0} s on-CPU.",
        cost.0, cost.1
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::nmse::Nmse;
    use crate::evaluate::score::ModelScore;

    fn windows(v: f64) -> WindowNmse {
        let w = |v: f64| Nmse {
            mean_percent: v,
            per_dof_percent: vec![Some(v)],
            start: 0,
            end: 1,
        };
        WindowNmse {
            steady: w(v),
            transient: w(10.0 * v),
            after_onset: w(2.0 * v),
        }
    }

    fn fold(case: &str, rom: f64, ae: f64, cubic: f64, arx: f64) -> RomFold {
        RomFold {
            format: LOO_FORMAT.into(),
            case: case.into(),
            fingerprint: "f".into(),
            train_case_count: 3,
            train_cases: vec!["a".into(), "b".into(), "c".into()],
            eval: CaseEval {
                case: case.into(),
                rom: windows(rom),
                autoencoder: windows(ae),
                decoder_bound: windows(0.0),
                predict_seconds: 0.0,
                predict_cpu_seconds: 0.0,
                duration_s: 500.0,
                baselines: vec![
                    ModelScore {
                        model: "static cubic".into(),
                        nmse: windows(cubic),
                    },
                    ModelScore {
                        model: "ARX".into(),
                        nmse: windows(arx),
                    },
                ],
                outside_envelope: None,
                steady_std_m: Vec::new(),
                rom_steady_offset_m: Vec::new(),
            },
            cost: FoldCost {
                ae_seconds: 1.0,
                ae_cpu_seconds: 1.0,
                lstm_seconds: 2.0,
                lstm_cpu_seconds: 2.0,
                ae_best_epoch: 0,
                lstm_best_epoch: 0,
                fold_seconds: 4.0,
                fold_cpu_seconds: 3.5,
            },
        }
    }

    #[test]
    fn summary_statistics_and_winners_over_the_folds() {
        // Three folds; the figures below are worked by hand from these numbers.
        let folds = [
            fold("p1", 0.1, 0.01, 0.2, 5.0),
            fold("p2", 0.3, 0.02, 0.05, 5.0),
            fold("p3", 2.0, 0.03, 0.5, 1.0),
        ];
        let s = summarise(&folds);
        let names: Vec<&str> = s.iter().map(|m| m.model.as_str()).collect();
        assert_eq!(
            names,
            [ROM, AUTOENCODER, DECODER_BOUND, "static cubic", "ARX"]
        );
        let rom = &s[0];
        assert!((rom.mean_percent - 2.4 / 3.0).abs() < 1e-12);
        assert_eq!(rom.median_percent, 0.3);
        assert_eq!((rom.worst_percent, rom.worst_case.as_str()), (2.0, "p3"));
        // The ROM wins p1 only, the cubic map p2 and p3; the autoencoder and the decoder bound
        // (0 on every fold here) never compete.
        assert_eq!(
            s.iter().map(|m| m.wins).collect::<Vec<_>>(),
            [1, 0, 0, 2, 0]
        );
        // An even count: the median is the mean of the middle two.
        let even = summarise(&folds[..2]);
        assert!((even[3].median_percent - 0.125).abs() < 1e-12);
        assert!(summarise(&[]).is_empty());
    }

    #[test]
    fn the_table_has_a_row_per_fold_and_the_summary_rows() {
        let folds = vec![
            fold("p1", 0.1, 0.01, 0.2, 5.0),
            fold("p2", 0.3, 0.02, 0.05, 5.0),
        ];
        let r = LooReport {
            format: LOO_FORMAT.into(),
            data_source: "d".into(),
            config: String::new(),
            requested: vec!["p1".into(), "p2".into(), "p3".into()],
            summary: summarise(&folds),
            folds,
        };
        let md = markdown(&r);
        assert!(md.contains("Folds finished: 2 of 3."), "{md}");
        let steady: Vec<&str> = md.lines().filter(|l| l.starts_with("| `p")).collect();
        assert_eq!(steady.len(), 4, "{md}");
        assert_eq!(
            steady[0],
            "| `p1` | 3 | 0.100 % | 0.010 % | 0.000 % | 0.200 % | 5.000 % | ROM (free run) |"
        );
        assert!(steady[1].ends_with("| static cubic |"), "{md}");
        // After the onset (twice the steady figures here): the cubic map is lowest on p2.
        assert_eq!(
            steady[3],
            "| `p2` | 3 | 0.600 % | 0.040 % | 0.000 % | 0.100 % | 10.000 % | static cubic |"
        );
        assert!(md.contains("| **mean** | | 0.200 % | 0.015 % | 0.000 % | 0.125 % | 5.000 % | |"));
        assert!(md.contains("| **lowest on** | | 1 of 2 | – | – | 1 of 2 | 0 of 2 | |"));
        assert!(md.contains("8 s wall, 7 s on-CPU"), "{md}");
    }
}
