//! The evaluation windows of `[eval]` in steps: steady state, transient and the transient
//! after its onset, the NMSE of a prediction in each, and the check that a case is long
//! enough for all three.

use std::ops::Range;

use serde::{Deserialize, Serialize};

use crate::config::EvalConfig;
use crate::data::case::Case;
use crate::error::Error;
use crate::evaluate::nmse::{nmse, Nmse};
use crate::tensor::Tensor;

/// The steps `start..end` of the time window `[from_s, to_s)` for a history of `steps`
/// samples at `dt` starting at t = 0 (clipped to the history; empty, possibly with
/// `start > end`, when the window lies outside it).
pub fn window_steps(steps: usize, dt: f64, from_s: f64, to_s: f64) -> Range<usize> {
    let start = ((from_s / dt) - 1e-9).ceil().max(0.0) as usize;
    let end = if to_s.is_finite() {
        (((to_s / dt) - 1e-9).ceil().max(0.0) as usize).min(steps)
    } else {
        steps
    };
    start.min(steps)..end
}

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

/// Step ranges `start..end` of the three windows (steady, transient, after onset) for a
/// history of `n ≥ 1` steps at `dt`, each non-empty.
pub fn windows(cfg: &EvalConfig, n: usize, dt: f64) -> [Range<usize>; 3] {
    let steady = window_steps(n, dt, cfg.steady_from_s, f64::INFINITY);
    let transient = window_steps(n, dt, 0.0, cfg.transient_to_s);
    let after_onset = window_steps(n, dt, cfg.onset_s, cfg.transient_to_s);
    let nonempty = |w: Range<usize>| {
        let a = w.start.min(n - 1);
        a..w.end.max(a + 1)
    };
    [nonempty(steady), nonempty(transient), nonempty(after_onset)]
}

/// NMSE of `pred` against `truth` in the three windows of `cfg`.
pub fn window_nmse(cfg: &EvalConfig, truth: &Tensor, pred: &Tensor, dt: f64) -> WindowNmse {
    let [s, t, o] = windows(cfg, truth.cols(), dt);
    WindowNmse {
        steady: nmse(truth, pred, s.start, s.end),
        transient: nmse(truth, pred, t.start, t.end),
        after_onset: nmse(truth, pred, o.start, o.end),
    }
}

/// Checks that `case` is long enough for every window of `cfg`: more than `steady_from_s`,
/// at least `transient_to_s`.
pub fn check_windows(case: &Case, cfg: &EvalConfig) -> Result<(), Error> {
    let duration = case.duration_s();
    if duration <= cfg.steady_from_s || duration < cfg.transient_to_s {
        return Err(Error::Data(format!(
            "case `{}` lasts {duration} s: the evaluation needs more than \
             eval.steady_from_s = {} s and at least eval.transient_to_s = {} s",
            case.name, cfg.steady_from_s, cfg.transient_to_s
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_three_windows_in_steps() {
        // 500 s at 50 Hz with the defaults: t ≥ 100 s, t < 50 s, 3 s ≤ t < 50 s.
        let w = windows(&EvalConfig::default(), 25_001, 0.02);
        assert_eq!(w, [5000..25_001, 0..2500, 150..2500]);
        // A history shorter than every window still gets non-empty ranges.
        let w = windows(&EvalConfig::default(), 100, 0.02);
        assert_eq!(w, [99..100, 0..100, 99..100]);
    }

    #[test]
    fn windows_in_steps() {
        // 500 s at 50 Hz: t ≥ 100 s starts at step 5000; the first 50 s are steps 0..2500.
        assert_eq!(window_steps(25001, 0.02, 100.0, f64::INFINITY), 5000..25001);
        assert_eq!(window_steps(25001, 0.02, 0.0, 50.0), 0..2500);
    }
}
