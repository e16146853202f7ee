//! Building a dataset with the FOM, for the pipeline, until fom-sim's own dataset builder
//! (issue 3) lands: `cases` load histories from `fom_sim::synthetic::operational_loads`,
//! each scaled by a severity factor (from calm to storm-like), simulated with the default
//! `fom_sim::Model`, written in the `manifest.json` layout. The last case is held out.

use std::path::Path;

use crate::cpu::Stopwatch;
use crate::data::{Case, Dataset};
use crate::Error;

/// Severity of case `c` of `n`: load scale from 0.5 to 1.6, spread so that the held-out
/// (last) case lies inside the training range rather than at its edge.
pub fn severity(c: usize, n: usize) -> f64 {
    let order = [0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.45, 1.6, 1.05];
    if n == order.len() {
        order[c]
    } else {
        0.5 + 1.1 * c as f64 / (n.max(2) - 1) as f64
    }
}

/// Simulates `cases` histories of `duration_s` at `dt_s` (2 threads), writes them under
/// `dir` and returns the dataset and the FOM's wall time for the held-out case.
pub fn build(
    dir: &Path,
    cases: usize,
    duration_s: f64,
    dt_s: f64,
    seed: u64,
) -> Result<(Dataset, f64), Error> {
    let model = fom_sim::Model::default();
    let run = |c: usize| -> Result<(Case, f64), Error> {
        let mut loads =
            fom_sim::synthetic::operational_loads(duration_s, dt_s, seed.wrapping_add(c as u64));
        let s = severity(c, cases);
        for ch in [&mut loads.fx, &mut loads.fy, &mut loads.mx, &mut loads.my] {
            ch.iter_mut().for_each(|v| *v *= s);
        }
        let t = Stopwatch::start();
        let response = fom_sim::simulate(&model, &loads)?;
        let (wall, _) = t.elapsed();
        Ok((
            Case::from_fom(&format!("case-{c:02}"), &loads, &response)?,
            wall,
        ))
    };
    let results: Vec<Result<(Case, f64), Error>> = std::thread::scope(|s| {
        let evens = s.spawn(|| (0..cases).step_by(2).map(run).collect::<Vec<_>>());
        let odds: Vec<_> = (1..cases).step_by(2).map(run).collect();
        let evens = evens.join().unwrap_or_default();
        let mut all = Vec::new();
        let (mut e, mut o) = (evens.into_iter(), odds.into_iter());
        for c in 0..cases {
            if let Some(r) = if c % 2 == 0 { e.next() } else { o.next() } {
                all.push(r);
            }
        }
        all
    });
    if results.len() != cases {
        return Err(Error::Data("a FOM simulation thread panicked".into()));
    }
    let mut all = Vec::new();
    for r in results {
        all.push(r?);
    }
    let (last, fom_seconds) = all.pop().ok_or_else(|| Error::Data("no cases".into()))?;
    let ds = Dataset {
        train: all.into_iter().map(|(c, _)| c).collect(),
        test: vec![last],
    };
    ds.write_dir(dir)?;
    Ok((ds, fom_seconds))
}
