//! Scoring on a case: any [`Predictor`] by its free-run NMSE in the three windows, and the
//! trained ROM in full, the way the study reports it (free-run ROM, the autoencoder alone)
//! plus the decoder bound.

use serde::{Deserialize, Serialize};

use crate::config::EvalConfig;
use crate::data::case::Case;
use crate::error::Error;
use crate::evaluate::decoder_bound::decoder_bound;
use crate::evaluate::nmse::window_std;
use crate::evaluate::predictor::Predictor;
use crate::evaluate::windows::{check_windows, window_nmse, windows, WindowNmse};
use crate::model::rom::Rom;
use crate::tensor::Tensor;
use crate::timing::{Elapsed, Stopwatch};

/// Fidelity and cost of the ROM on one case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseEval {
    /// Case name.
    pub case: String,
    /// Free-run ROM vs truth.
    pub rom: WindowNmse,
    /// Autoencoder reconstruction vs truth: the study's reference, *not* a bound on the ROM
    /// (see [`crate::evaluate::decoder_bound`]).
    pub autoencoder: WindowNmse,
    /// Best latent per snapshot through the decoder ([`decoder_bound`], from the encoder's and
    /// the ROM's latents): a floor for any latent trajectory, the ROM's included, up to the
    /// search being local.
    pub decoder_bound: WindowNmse,
    /// Host (f64) free-run prediction wall time for the whole case (s).
    pub predict_seconds: f64,
    /// The same, on-CPU time (s).
    pub predict_cpu_seconds: f64,
    /// Simulated duration of the case (s).
    pub duration_s: f64,
    /// The baselines' free runs on the same case and windows (empty when none were given).
    #[serde(default)]
    pub baselines: Vec<ModelScore>,
    /// Fraction of the case's load samples outside the model's training envelope
    /// ([`Rom::outside_envelope`]; `None` for a model without one): how much of the history
    /// the ROM extrapolates on.
    #[serde(default)]
    pub outside_envelope: Option<f64>,
    /// Standard deviation of each true DOF over the steady-state window (m; empty in a
    /// `metrics.json` written before it was recorded): the NMSE's per-DOF normaliser, so a
    /// reader can tell a large NMSE on a DOF that hardly moves from a large error.
    #[serde(default)]
    pub steady_std_m: Vec<f64>,
    /// The free-run ROM's mean error (prediction − truth) of each DOF over the steady-state
    /// window (m; empty when not recorded): the constant offset within its NMSE, which is
    /// `100 · (offset² + variance of the error) / σ²` per DOF.
    #[serde(default)]
    pub rom_steady_offset_m: Vec<f64>,
}

/// A named model's NMSE on a case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelScore {
    /// The model's label ([`Predictor::label`]).
    pub model: String,
    /// Its free-run NMSE in the three windows.
    pub nmse: WindowNmse,
}

impl CaseEval {
    /// The model with the lowest steady-state NMSE among the free-running ROM (labelled
    /// `ROM`) and the baselines, and that NMSE (%). A NaN score never wins.
    pub fn winner(&self) -> (&str, f64) {
        let mut best = ("ROM", self.rom.steady.mean_percent);
        for b in &self.baselines {
            let v = b.nmse.steady.mean_percent;
            if v < best.1 || best.1.is_nan() {
                best = (b.model.as_str(), v);
            }
        }
        best
    }
}

/// Predictions kept for plotting (`dofs × steps`, m).
#[derive(Clone, Debug)]
pub struct Predictions {
    /// Free-run ROM displacements.
    pub rom: Tensor,
    /// Autoencoder reconstruction.
    pub autoencoder: Tensor,
}

/// The decoder bound in the three windows of `cfg`.
fn window_bound(
    cfg: &EvalConfig,
    rom: &Rom,
    truth: &Tensor,
    starts: &[&Tensor],
    dt: f64,
) -> WindowNmse {
    let [s, t, o] = windows(cfg, truth.cols(), dt);
    WindowNmse {
        steady: decoder_bound(rom, truth, starts, s.start, s.end),
        transient: decoder_bound(rom, truth, starts, t.start, t.end),
        after_onset: decoder_bound(rom, truth, starts, o.start, o.end),
    }
}

/// Checks that `case` can be scored by `rom` under `cfg`: the model's DOFs and sample period,
/// and a history long enough for every window (more than `steady_from_s`, at least
/// `transient_to_s`).
pub fn check_case(rom: &Rom, case: &Case, cfg: &EvalConfig) -> Result<(), Error> {
    let bad = |m: String| Err(Error::Data(format!("case `{}`: {m}", case.name)));
    if case.dof_names != rom.dof_names {
        return bad(format!(
            "{} DOFs ({}…), the model has {} ({}…)",
            case.dof_names.len(),
            case.dof_names.first().map_or("", String::as_str),
            rom.dof_names.len(),
            rom.dof_names.first().map_or("", String::as_str)
        ));
    }
    if (case.dt - rom.dt_s).abs() > 1e-6 * rom.dt_s {
        return bad(format!(
            "sampled at dt = {} s, the model runs at dt = {} s",
            case.dt, rom.dt_s
        ));
    }
    check_windows(case, cfg)
}

/// The ROM's evaluation on one case: the scores and the predictions behind them.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// The scores (what `metrics.json` records).
    pub scores: CaseEval,
    /// The ROM's and the autoencoder's displacements (what the figures show).
    pub predictions: Predictions,
}

/// Runs the ROM (free run from rest) and the autoencoder on `case`, searches the decoder
/// bound from both their latents, and scores each of `baselines` ([`score`]) on the same
/// windows. See [`check_case`] for what the case must satisfy.
///
/// # Errors
/// A baseline's, as [`score`].
pub fn evaluate(
    rom: &Rom,
    baselines: &[&dyn Predictor],
    case: &Case,
    cfg: &EvalConfig,
) -> Result<Evaluation, Error> {
    let t = Stopwatch::start();
    let z_rom = rom.predict_latent(&case.loads);
    let pred = rom.with_inertia(rom.decode(&z_rom), &case.loads);
    let Elapsed {
        wall_s: predict_seconds,
        cpu_s: predict_cpu_seconds,
    } = t.elapsed();
    let x = &case.response;
    // The autoencoder and the decoder bound work on what they model: the displacements less
    // the inertia correction, which is added back to the autoencoder's reconstruction.
    let x_qs = rom.quasi_static(x, &case.loads);
    let z_enc = rom.encode(&x_qs);
    let ae = rom.with_inertia(rom.decode(&z_enc), &case.loads);
    let [steady, _, _] = windows(cfg, x.cols(), case.dt);
    let eval = CaseEval {
        steady_std_m: window_std(x, steady.start, steady.end),
        rom_steady_offset_m: mean_error(x, &pred, steady),
        case: case.name.clone(),
        rom: window_nmse(cfg, x, &pred, case.dt),
        autoencoder: window_nmse(cfg, x, &ae, case.dt),
        decoder_bound: window_bound(cfg, rom, &x_qs, &[&z_enc, &z_rom], case.dt),
        predict_seconds,
        predict_cpu_seconds,
        duration_s: case.duration_s(),
        outside_envelope: rom.outside_envelope(&case.loads),
        baselines: baselines
            .iter()
            .map(|b| {
                Ok(ModelScore {
                    model: b.label(),
                    nmse: score(*b, case, cfg)?.nmse,
                })
            })
            .collect::<Result<_, Error>>()?,
    };
    Ok(Evaluation {
        scores: eval,
        predictions: Predictions {
            rom: pred,
            autoencoder: ae,
        },
    })
}

/// The mean of `pred − truth` of every DOF over `steps` (m).
fn mean_error(truth: &Tensor, pred: &Tensor, steps: std::ops::Range<usize>) -> Vec<f64> {
    let n = steps.len() as f64;
    (0..truth.rows())
        .map(|j| {
            steps
                .clone()
                .map(|k| pred.get(j, k) - truth.get(j, k))
                .sum::<f64>()
                / n
        })
        .collect()
}

/// One predictor's free run on a case.
#[derive(Clone, Debug)]
pub struct Scored {
    /// NMSE in the three windows.
    pub nmse: WindowNmse,
    /// Time the prediction took.
    pub elapsed: Elapsed,
    /// The predicted displacements (`dofs × steps`, m).
    pub prediction: Tensor,
}

/// Runs `predictor` on `case`'s loads and scores it against the case's response in the three
/// windows of `cfg`.
///
/// # Errors
/// The predictor's own, or [`Error::Data`] when its output is not shaped like the response.
pub fn score(predictor: &dyn Predictor, case: &Case, cfg: &EvalConfig) -> Result<Scored, Error> {
    let t = Stopwatch::start();
    let prediction = predictor.predict(&case.loads)?;
    let elapsed = t.elapsed();
    let (r, p) = (&case.response, &prediction);
    if (p.rows(), p.cols()) != (r.rows(), r.cols()) {
        return Err(Error::Data(format!(
            "case `{}`: {} predicts {} DOFs × {} steps, the response has {} × {}",
            case.name,
            predictor.label(),
            p.rows(),
            p.cols(),
            r.rows(),
            r.cols()
        )));
    }
    Ok(Scored {
        nmse: window_nmse(cfg, r, p, case.dt),
        elapsed,
        prediction,
    })
}

/// [`evaluate`] (with `baselines`) on each of `cases`, after checking all of them first ([`check_case`]), so a
/// bad case fails before any work.
pub fn evaluate_cases(
    rom: &Rom,
    baselines: &[&dyn Predictor],
    cases: &[&Case],
    cfg: &EvalConfig,
) -> Result<Vec<CaseEval>, Error> {
    for c in cases {
        check_case(rom, c, cfg)?;
    }
    cases
        .iter()
        .map(|c| Ok(evaluate(rom, baselines, c, cfg)?.scores))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cases_are_checked_against_the_model_before_any_work() {
        let ds = crate::data::synthetic::dataset(
            &crate::data::synthetic::SyntheticSpec {
                nodes: 4,
                cases: 3,
                duration_s: 30.0,
                dt_s: 0.02,
            },
            2,
        );
        let mut rom = crate::model::rom::tests::random_rom(4, 4, 4, 8, 8);
        rom.dof_names.clone_from(&ds.test[0].dof_names);
        let cfg = EvalConfig {
            steady_from_s: 10.0,
            transient_to_s: 5.0,
            onset_s: 1.0,
            plot_window_s: 5.0,
        };
        let good = &ds.test[0];
        let evals = evaluate_cases(&rom, &[], &[good, &ds.train[0]], &cfg).unwrap();
        assert_eq!(evals.len(), 2);
        let direct = evaluate(&rom, &[], good, &cfg).unwrap().scores;
        assert_eq!(
            (
                &evals[0].rom,
                &evals[0].autoencoder,
                &evals[0].decoder_bound
            ),
            (&direct.rom, &direct.autoencoder, &direct.decoder_bound)
        );
        // The ROM as a plain predictor scores exactly as in its full evaluation.
        let plain = score(&rom, good, &cfg).unwrap();
        assert_eq!(plain.nmse, direct.rom);
        assert_eq!(plain.prediction, rom.predict(&good.loads));
        // The recorded offsets and standard deviations are those of that prediction over the
        // steady window.
        let from = (cfg.steady_from_s / good.dt).round() as usize;
        let n = (good.response.cols() - from) as f64;
        for j in 0..good.response.rows() {
            let err: Vec<f64> = (from..good.response.cols())
                .map(|k| plain.prediction.get(j, k) - good.response.get(j, k))
                .collect();
            let offset = err.iter().sum::<f64>() / n;
            assert!(
                (direct.rom_steady_offset_m[j] - offset).abs() <= 1e-12 * offset.abs().max(1e-12)
            );
            let truth: Vec<f64> = (from..good.response.cols())
                .map(|k| good.response.get(j, k))
                .collect();
            let mean = truth.iter().sum::<f64>() / n;
            let sd = (truth.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
            assert!((direct.steady_std_m[j] - sd).abs() <= 1e-12 * sd.max(1e-300));
        }
        // Given as a baseline, the same model gets the same row, and ties go to the ROM.
        let with = evaluate(&rom, &[&rom as &dyn Predictor], good, &cfg)
            .unwrap()
            .scores;
        assert_eq!(with.baselines.len(), 1);
        assert_eq!(
            (with.baselines[0].model.as_str(), &with.baselines[0].nmse),
            ("ROM, host f64", &direct.rom)
        );
        assert_eq!(with.winner(), ("ROM", direct.rom.steady.mean_percent));
        let mut better = with.clone();
        better.baselines[0].nmse.steady.mean_percent = 0.5 * direct.rom.steady.mean_percent;
        assert_eq!(better.winner().0, "ROM, host f64");
        better.rom.steady.mean_percent = f64::NAN;
        assert_eq!(better.winner().0, "ROM, host f64");

        let mut slow = good.clone();
        slow.dt = 0.01;
        let e = evaluate_cases(&rom, &[], &[good, &slow], &cfg).unwrap_err();
        assert!(e.to_string().contains("dt = 0.01 s"), "{e}");
        let mut other = good.clone();
        other.dof_names[0] = "q1".into();
        let e = check_case(&rom, &other, &cfg).unwrap_err();
        assert!(e.to_string().contains("q1"), "{e}");
        let long = EvalConfig {
            steady_from_s: 30.0,
            ..cfg
        };
        let e = check_case(&rom, good, &long).unwrap_err();
        assert!(e.to_string().contains("eval.steady_from_s = 30 s"), "{e}");
    }

    /// A predictor that drops the last DOF: its output cannot be scored.
    struct Short(Rom);

    impl Predictor for Short {
        fn label(&self) -> String {
            "short".into()
        }
        fn predict(&self, loads: &Tensor) -> Result<Tensor, Error> {
            let x = self.0.predict(loads);
            Ok(Tensor::from_fn(x.rows() - 1, x.cols(), |i, j| x.get(i, j)))
        }
    }

    #[test]
    fn a_prediction_of_the_wrong_shape_is_refused_by_name() {
        let rom = crate::model::rom::tests::random_rom(5, 4, 2, 4, 6);
        let spec = crate::data::synthetic::SyntheticSpec {
            nodes: 3,
            cases: 2,
            duration_s: 4.0,
            dt_s: 0.02,
        };
        let case = &crate::data::synthetic::dataset(&spec, 1).test[0];
        let e = score(&Short(rom), case, &EvalConfig::default()).unwrap_err();
        assert!(e.to_string().contains("short predicts 5 DOFs"), "{e}");
    }
}
