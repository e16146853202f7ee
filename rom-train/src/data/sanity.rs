//! A sanity check of the training data before any training: a robust outlier test per
//! channel, so an absurd finite value (a displacement of 1e300 m from a broken solver or a
//! unit mix-up) stops the run with the case, channel and step named, instead of being
//! trained on and breaking the scalings (a scale of infinity written as `null`).
//!
//! Per channel (each load channel, each output DOF), over every sample of every training
//! case: the median `m` and the median absolute deviation `MAD`, the robust standard
//! deviation `s = 1.4826 · MAD` (equal to σ for normal data). A sample is an outlier when
//! `|x − m| > OUTLIER_SIGMAS · s`. The limit is far above anything a real load history
//! reaches (an extreme storm case next to idle cases stays within a few hundred `s`), and
//! far below what breaks the scalings. Where more than half the samples share one value
//! (`MAD = 0`, e.g. a channel that is zero except in a few cases), `s` is taken from the
//! samples that differ from the median instead. Independently of the statistics, no value
//! may exceed [`ABS_LIMIT`] in magnitude (no load in N or N·m, no displacement in m comes
//! near it, and squares of such values stay far from f64 overflow).

use crate::data::case::Case;
use crate::error::Error;
use crate::tensor::Tensor;

/// Robust standard deviations from the median beyond which a sample is an outlier.
pub const OUTLIER_SIGMAS: f64 = 1e4;

/// Largest magnitude any training value may have (SI units).
pub const ABS_LIMIT: f64 = 1e15;

/// The normal distribution's σ / MAD.
const MAD_TO_SIGMA: f64 = 1.4826;

/// Checks the training `cases`; the error names the first outlier's case, channel and step.
pub fn check(cases: &[Case]) -> Result<(), Error> {
    let Some(first) = cases.first() else {
        return Ok(());
    };
    let load_names = fom_sim::io::LOAD_CHANNELS;
    let channels = first.loads.rows().min(load_names.len());
    for (c, name) in load_names.iter().enumerate().take(channels) {
        check_channel(cases, &|case| &case.loads, c, &format!("load `{name}`"))?;
    }
    for (r, name) in first.dof_names.iter().enumerate() {
        check_channel(
            cases,
            &|case| &case.response,
            r,
            &format!("output `{name}`"),
        )?;
    }
    Ok(())
}

fn values<'a>(t: &'a Tensor, row: usize) -> impl Iterator<Item = f64> + 'a {
    let rows = t.rows();
    (0..t.cols()).filter_map(move |k| t.data().get(k * rows + row).copied())
}

fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    let (_, m, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
    *m
}

fn check_channel(
    cases: &[Case],
    tensor: &dyn Fn(&Case) -> &Tensor,
    row: usize,
    what: &str,
) -> Result<(), Error> {
    let mut all: Vec<f64> = cases.iter().flat_map(|c| values(tensor(c), row)).collect();
    if all.is_empty() {
        return Ok(());
    }
    let outlier = |case: &Case, k: usize, x: f64, detail: String| {
        Error::Data(format!(
            "case `{}`, {what}, step {k}: {x:e} {detail}; fix or remove the case before training",
            case.name
        ))
    };
    for case in cases {
        if let Some((k, x)) = values(tensor(case), row)
            .enumerate()
            .find(|(_, x)| x.is_nan() || x.abs() > ABS_LIMIT)
        {
            return Err(outlier(
                case,
                k,
                x,
                format!("exceeds the magnitude limit {ABS_LIMIT:e}"),
            ));
        }
    }
    let m = median(&mut all);
    let mut dev: Vec<f64> = all.iter().map(|x| (x - m).abs()).collect();
    let mut s = MAD_TO_SIGMA * median(&mut dev);
    if s == 0.0 {
        let mut off: Vec<f64> = dev.into_iter().filter(|d| *d > 0.0).collect();
        if off.is_empty() {
            return Ok(()); // a constant channel has no outliers
        }
        s = MAD_TO_SIGMA * median(&mut off);
    }
    for case in cases {
        if let Some((k, x)) = values(tensor(case), row)
            .enumerate()
            .find(|(_, x)| (x - m).abs() > OUTLIER_SIGMAS * s)
        {
            return Err(outlier(
                case,
                k,
                x,
                format!(
                    "is {:.3e} robust standard deviations ({s:.3e}) from the channel's median \
                     {m:.6e}, beyond the outlier limit {OUTLIER_SIGMAS:e}",
                    (x - m).abs() / s
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(name: &str, steps: usize, f: impl Fn(usize, usize) -> f64) -> Case {
        Case {
            name: name.into(),
            dt: 0.02,
            loads: Tensor::from_fn(4, steps, |r, k| 1e6 * f(r, k)),
            response: Tensor::from_fn(2, steps, |r, k| 0.01 * f(r, k)),
            dof_names: vec!["x1".into(), "y1".into()],
        }
    }

    #[test]
    fn realistic_data_passes_and_one_absurd_value_is_named() {
        // A calm case and a storm case 300x larger: heavy tails, but no outlier.
        let calm = case("calm", 2000, |r, k| ((k + r) as f64 * 0.1).sin());
        let storm = case("storm", 2000, |r, k| {
            300.0 * ((k * (r + 1)) as f64 * 0.07).cos()
        });
        let mut cases = vec![calm, storm];
        check(&cases).unwrap();
        // One displacement of 1e300 m, as a broken solver wrote it.
        let rows = cases[1].response.rows();
        cases[1].response.data_mut()[517 * rows + 1] = 1e300;
        let e = check(&cases).unwrap_err().to_string();
        assert!(
            e.contains("case `storm`") && e.contains("output `y1`") && e.contains("step 517"),
            "{e}"
        );
        // Below the magnitude limit, the robust test finds it: 1e6 m against centimetres.
        cases[1].response.data_mut()[517 * rows + 1] = 1e6;
        let e = check(&cases).unwrap_err().to_string();
        assert!(
            e.contains("robust standard deviations") && e.contains("step 517"),
            "{e}"
        );
    }

    #[test]
    fn a_channel_zero_in_most_cases_is_not_an_outlier() {
        // fy is zero except in one case (MAD = 0): its values are judged among themselves.
        let a = case(
            "a",
            1000,
            |r, k| if r == 1 { 0.0 } else { (k as f64).sin() },
        );
        let b = case("b", 300, |_, k| 2.0 + (k as f64 * 0.3).sin());
        check(&[a, b]).unwrap();
    }
}
