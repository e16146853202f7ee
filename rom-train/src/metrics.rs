//! Evaluation of a trained model on a held-out case: the study's NMSE windows for the ROM
//! (free run), the autoencoder alone and the decoder bound, and the prediction time.

use crate::cpu::Stopwatch;

use serde::{Deserialize, Serialize};

use crate::bound::decoder_bound;
use crate::config::EvalConfig;
use crate::data::Case;
use crate::eval::{nmse, window_steps, Nmse};
use crate::tensor::Tensor;
use crate::{Error, Rom};

/// NMSE of one model on one case: steady state, transient, and the transient after its onset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WindowNmse {
    /// `t ≥ steady_from_s`.
    pub steady: Nmse,
    /// `t < transient_to_s`.
    pub transient: Nmse,
    /// `onset_s ≤ t < transient_to_s`: the transient without the ringing at its onset.
    pub after_onset: Nmse,
}

/// Step ranges of the three windows (steady, transient, after onset), each non-empty.
fn windows(cfg: &EvalConfig, n: usize, dt: f64) -> [(usize, usize); 3] {
    let (s0, s1) = window_steps(n, dt, cfg.steady_from_s, f64::INFINITY);
    let (t0, t1) = window_steps(n, dt, 0.0, cfg.transient_to_s);
    let (o0, o1) = window_steps(n, dt, cfg.onset_s, cfg.transient_to_s);
    let nonempty = |(a, b): (usize, usize)| {
        let a = a.min(n - 1);
        (a, b.max(a + 1))
    };
    [nonempty((s0, s1)), nonempty((t0, t1)), nonempty((o0, o1))]
}

/// Fidelity and cost of the ROM on one case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseEval {
    /// Case name.
    pub case: String,
    /// Free-run ROM vs truth.
    pub rom: WindowNmse,
    /// Autoencoder reconstruction vs truth: the study's reference, *not* a bound on the ROM
    /// (see [`crate::bound`]).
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
}

/// Predictions kept for plotting.
#[derive(Clone, Debug)]
pub struct Predictions {
    /// Free-run ROM displacements.
    pub rom: Tensor,
    /// Autoencoder reconstruction.
    pub autoencoder: Tensor,
}

/// NMSE of `pred` against `truth` in the three windows of `cfg`.
pub fn window_nmse(cfg: &EvalConfig, truth: &Tensor, pred: &Tensor, dt: f64) -> WindowNmse {
    let [s, t, o] = windows(cfg, truth.cols(), dt);
    WindowNmse {
        steady: nmse(truth, pred, s.0, s.1),
        transient: nmse(truth, pred, t.0, t.1),
        after_onset: nmse(truth, pred, o.0, o.1),
    }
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
        steady: decoder_bound(rom, truth, starts, s.0, s.1),
        transient: decoder_bound(rom, truth, starts, t.0, t.1),
        after_onset: decoder_bound(rom, truth, starts, o.0, o.1),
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

/// Checks that `case` is long enough for every window of `cfg`: more than `steady_from_s`,
/// at least `transient_to_s`.
pub fn check_windows(case: &Case, cfg: &EvalConfig) -> Result<(), Error> {
    let duration = (case.steps() - 1) as f64 * case.dt;
    if duration <= cfg.steady_from_s || duration < cfg.transient_to_s {
        return Err(Error::Data(format!(
            "case `{}` lasts {duration} s: the evaluation needs more than \
             eval.steady_from_s = {} s and at least eval.transient_to_s = {} s",
            case.name, cfg.steady_from_s, cfg.transient_to_s
        )));
    }
    Ok(())
}

/// Runs the ROM (free run from rest) and the autoencoder on `case`, and searches the decoder
/// bound from both their latents. See [`check_case`] for what the case must satisfy.
pub fn evaluate(rom: &Rom, case: &Case, cfg: &EvalConfig) -> (CaseEval, Predictions) {
    let t = Stopwatch::start();
    let z_rom = rom.predict_latent(&case.loads);
    let pred = rom.decode(&z_rom);
    let (predict_seconds, predict_cpu_seconds) = t.elapsed();
    let x = &case.response;
    let z_enc = rom.encode(x);
    let ae = rom.decode(&z_enc);
    let eval = CaseEval {
        case: case.name.clone(),
        rom: window_nmse(cfg, x, &pred, case.dt),
        autoencoder: window_nmse(cfg, x, &ae, case.dt),
        decoder_bound: window_bound(cfg, rom, x, &[&z_enc, &z_rom], case.dt),
        predict_seconds,
        predict_cpu_seconds,
        duration_s: (case.steps() - 1) as f64 * case.dt,
    };
    (
        eval,
        Predictions {
            rom: pred,
            autoencoder: ae,
        },
    )
}

/// [`evaluate`] on each of `cases`, after checking all of them first ([`check_case`]), so a
/// bad case fails before any work.
pub fn evaluate_cases(
    rom: &Rom,
    cases: &[&Case],
    cfg: &EvalConfig,
) -> Result<Vec<CaseEval>, Error> {
    for c in cases {
        check_case(rom, c, cfg)?;
    }
    Ok(cases.iter().map(|c| evaluate(rom, c, cfg).0).collect())
}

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

    #[test]
    fn the_three_windows_in_steps() {
        // 500 s at 50 Hz with the defaults: t ≥ 100 s, t < 50 s, 3 s ≤ t < 50 s.
        let w = windows(&EvalConfig::default(), 25_001, 0.02);
        assert_eq!(w, [(5000, 25_001), (0, 2500), (150, 2500)]);
        // A history shorter than every window still gets non-empty ranges.
        let w = windows(&EvalConfig::default(), 100, 0.02);
        assert_eq!(w, [(99, 100), (0, 100), (99, 100)]);
    }

    #[test]
    fn onset_must_lie_inside_the_transient() {
        let mut cfg = crate::Config::default();
        cfg.eval.onset_s = cfg.eval.transient_to_s;
        assert!(cfg.validate().unwrap_err().to_string().contains("onset_s"));
        cfg.eval.onset_s = -1.0;
        assert!(cfg.validate().is_err());
        cfg.eval.onset_s = 0.0;
        assert!(cfg.validate().is_ok());
    }

    #[test]
    fn cases_are_checked_against_the_model_before_any_work() {
        let ds = crate::synthetic::dataset(
            &crate::synthetic::SyntheticSpec {
                nodes: 4,
                cases: 3,
                duration_s: 30.0,
                dt_s: 0.02,
            },
            2,
        );
        let mut rom = crate::export::tests::random_rom(4, 4, 4, 8, 8);
        rom.dof_names.clone_from(&ds.test[0].dof_names);
        let cfg = EvalConfig {
            steady_from_s: 10.0,
            transient_to_s: 5.0,
            onset_s: 1.0,
            plot_window_s: 5.0,
        };
        let good = &ds.test[0];
        let evals = evaluate_cases(&rom, &[good, &ds.train[0]], &cfg).unwrap();
        assert_eq!(evals.len(), 2);
        let direct = evaluate(&rom, good, &cfg).0;
        assert_eq!(
            (
                &evals[0].rom,
                &evals[0].autoencoder,
                &evals[0].decoder_bound
            ),
            (&direct.rom, &direct.autoencoder, &direct.decoder_bound)
        );
        let t = table(&evals, &cfg);
        assert!(t.lines().count() == 4 && t.contains(&good.name), "{t}");

        let mut slow = good.clone();
        slow.dt = 0.01;
        let e = evaluate_cases(&rom, &[good, &slow], &cfg).unwrap_err();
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
}
