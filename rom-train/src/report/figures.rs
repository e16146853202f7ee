//! The report's figures as PNG: the study's true vs autoencoder and true vs ROM for X1, X15,
//! X30, Y1, Y15, Y30, steady state and transient, with spectra, and the loss curves.
//!
//! Drawn with the workspace's one plotting setup, [`fom_sim::plot`]: plotters' pure-Rust
//! bitmap backend, text in the font bundled with fom-sim, no system library.

use std::path::Path;

use fom_sim::plot::{register_font, FONT_FAMILY};
use plotters::prelude::*;
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

use crate::config::Config;
use crate::data::case::Case;
use crate::error::Error;
use crate::evaluate::score::Predictions;
use crate::evaluate::windows::window_steps;
use crate::tensor::Tensor;
use crate::train::autoencoder::EpochLoss;
use crate::train::fit::TrainSummary;
use crate::train::latent_lstm::SeqEpoch;

/// The DOFs the study plots (`x1, x15, x30, y1, y15, y30`), as indices into `names`;
/// histories with fewer nodes get first, middle and last node per direction instead.
pub fn study_dofs(names: &[String]) -> Vec<usize> {
    let wanted = ["x1", "x15", "x30", "y1", "y15", "y30"];
    let found: Vec<usize> = wanted
        .iter()
        .filter_map(|w| names.iter().position(|n| n == w))
        .collect();
    if found.len() == wanted.len() {
        return found;
    }
    let half = names.len() / 2;
    let pick = |base: usize| [base, base + (half - 1) / 2, base + half - 1];
    pick(0).into_iter().chain(pick(half)).collect()
}

/// Single-sided amplitude spectrum of `x` (mean removed): `(frequency Hz, amplitude)` up to
/// `f_max` Hz.
pub fn amplitude_spectrum(x: &[f64], dt: f64, f_max: f64) -> Vec<(f64, f64)> {
    let n = x.len();
    if n < 2 {
        return Vec::new();
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let mut buf: Vec<Complex<f64>> = x.iter().map(|v| Complex::new(v - mean, 0.0)).collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    let df = 1.0 / (n as f64 * dt);
    (1..n / 2)
        .map(|k| (k as f64 * df, 2.0 * buf[k].norm() / n as f64))
        .take_while(|(f, _)| *f <= f_max)
        .collect()
}

fn plot_err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> Error + '_ {
    move |e| Error::Model(format!("plot {}: {e}", path.display()))
}

/// One comparison figure: a row per DOF, time series left, spectrum right.
///
/// `window` is the step range shown in the time series; the spectrum uses `spectrum_window`.
#[allow(clippy::too_many_arguments)]
pub fn comparison_figure(
    path: &Path,
    title: &str,
    truth: &Tensor,
    model: &Tensor,
    model_label: &str,
    names: &[String],
    dt: f64,
    window: (usize, usize),
    spectrum_window: (usize, usize),
) -> Result<(), Error> {
    register_font()?;
    let dofs = study_dofs(names);
    let root = BitMapBackend::new(path, (1400, 220 * dofs.len() as u32 + 60)).into_drawing_area();
    let e = plot_err(path);
    root.fill(&WHITE).map_err(&e)?;
    let root = root.titled(title, (FONT_FAMILY, 26)).map_err(&e)?;
    let rows = root.split_evenly((dofs.len(), 2));
    let blue = RGBColor(31, 119, 180);
    let orange = RGBColor(255, 127, 14);
    for (r, &j) in dofs.iter().enumerate() {
        let series = |t: &Tensor, (a, b): (usize, usize)| -> Vec<(f64, f64)> {
            (a..b).map(|k| (k as f64 * dt, t.get(j, k) * 1e3)).collect()
        };
        let (tt, mm) = (series(truth, window), series(model, window));
        let lo = tt
            .iter()
            .chain(&mm)
            .map(|p| p.1)
            .fold(f64::INFINITY, f64::min);
        let hi = tt
            .iter()
            .chain(&mm)
            .map(|p| p.1)
            .fold(f64::NEG_INFINITY, f64::max);
        let pad = 0.05 * (hi - lo).max(1e-9);
        let (t0, t1) = (
            window.0 as f64 * dt,
            (window.1 - 1).max(window.0 + 1) as f64 * dt,
        );
        let name = names[j].to_uppercase();
        let mut chart = ChartBuilder::on(&rows[2 * r])
            .caption(format!("{name}: displacement (mm)"), (FONT_FAMILY, 16))
            .margin(6)
            .x_label_area_size(28)
            .y_label_area_size(60)
            .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .light_line_style(WHITE)
            .draw()
            .map_err(&e)?;
        chart
            .draw_series(LineSeries::new(tt, blue.stroke_width(2)))
            .map_err(&e)?
            .label("true (FOM)")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], blue));
        chart
            .draw_series(DashedLineSeries::new(mm, 6, 4, orange.stroke_width(2)))
            .map_err(&e)?
            .label(model_label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], orange));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(&e)?;

        let col = |t: &Tensor| -> Vec<f64> {
            (spectrum_window.0..spectrum_window.1)
                .map(|k| t.get(j, k))
                .collect()
        };
        let f_max = (0.5 / dt).min(5.0);
        let st = amplitude_spectrum(&col(truth), dt, f_max);
        let sm = amplitude_spectrum(&col(model), dt, f_max);
        let floor = st.iter().map(|p| p.1).fold(0.0, f64::max) * 1e-6 + 1e-15;
        let clip = |v: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
            v.into_iter()
                .map(|(f, a)| (f, a.max(floor) * 1e3))
                .collect()
        };
        let (st, sm) = (clip(st), clip(sm));
        let amax = st
            .iter()
            .chain(&sm)
            .map(|p| p.1)
            .fold(floor * 1e3, f64::max);
        let mut chart = ChartBuilder::on(&rows[2 * r + 1])
            .caption(
                format!("{name}: amplitude spectrum (mm)"),
                (FONT_FAMILY, 16),
            )
            .margin(6)
            .x_label_area_size(28)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..f_max, ((floor * 1e3)..(amax * 2.0)).log_scale())
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc("f (Hz)")
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .light_line_style(WHITE)
            .draw()
            .map_err(&e)?;
        chart
            .draw_series(LineSeries::new(st, blue.stroke_width(1)))
            .map_err(&e)?;
        chart
            .draw_series(LineSeries::new(sm, orange.stroke_width(1)))
            .map_err(&e)?;
    }
    root.present().map_err(&e)?;
    Ok(())
}

/// Loss curves: autoencoder (train, validation) and LSTM (train, free-run validation).
pub fn loss_figure(path: &Path, ae: &[EpochLoss], lstm: &[SeqEpoch]) -> Result<(), Error> {
    register_font()?;
    let e = plot_err(path);
    let root = BitMapBackend::new(path, (1400, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let panels = root.split_evenly((1, 2));
    let blue = RGBColor(31, 119, 180);
    let orange = RGBColor(255, 127, 14);
    let curves: [(&str, Vec<f64>, Vec<f64>, &str); 2] = [
        (
            "autoencoder: MSE (normalised DOFs)",
            ae.iter().map(|l| l.train).collect(),
            ae.iter().map(|l| l.val).collect(),
            "validation",
        ),
        (
            "LSTM: latent MSE (normalised)",
            lstm.iter().map(|l| l.train).collect(),
            lstm.iter().map(|l| l.val).collect(),
            "free-run validation",
        ),
    ];
    for (panel, (title, train, val, val_label)) in panels.iter().zip(curves) {
        let finite = train
            .iter()
            .chain(&val)
            .copied()
            .filter(|v| v.is_finite() && *v > 0.0);
        let lo = finite.clone().fold(f64::INFINITY, f64::min);
        let hi = finite.fold(0.0, f64::max);
        if !(lo.is_finite() && hi > 0.0) {
            continue;
        }
        let n = train.len().max(2) as f64;
        let mut chart = ChartBuilder::on(panel)
            .caption(title, (FONT_FAMILY, 18))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d(1.0..n, ((lo * 0.8)..(hi * 1.25)).log_scale())
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc("epoch")
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(&e)?;
        let pts = |v: &[f64]| -> Vec<(f64, f64)> {
            v.iter()
                .enumerate()
                .filter(|(_, y)| y.is_finite() && **y > 0.0)
                .map(|(i, y)| ((i + 1) as f64, *y))
                .collect()
        };
        chart
            .draw_series(LineSeries::new(pts(&train), blue.stroke_width(2)))
            .map_err(&e)?
            .label("train")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], blue));
        chart
            .draw_series(LineSeries::new(pts(&val), orange.stroke_width(2)))
            .map_err(&e)?
            .label(val_label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], orange));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(&e)?;
    }
    root.present().map_err(&e)?;
    Ok(())
}

/// One figure of the report: its file name in the output directory and, when it could not
/// be drawn, why (the report then says so instead of the run failing).
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// File name, e.g. `rom_steady.png`.
    pub file: String,
    /// The drawing error, if any.
    pub error: Option<String>,
}

/// Writes the report's figures for the held-out case `test` into `out`: true vs autoencoder
/// and vs ROM, steady state and transient, and the loss curves of `summary`.
pub fn write_figures(
    cfg: &Config,
    dof_names: &[String],
    test: &Case,
    preds: &Predictions,
    summary: &TrainSummary,
    out: &Path,
) -> Vec<Figure> {
    let n = test.steps();
    let s0 = window_steps(n, test.dt, cfg.eval.steady_from_s, f64::INFINITY).start;
    let s0 = s0.min(n.saturating_sub(2));
    let s1 = window_steps(
        n,
        test.dt,
        0.0,
        cfg.eval.steady_from_s + cfg.eval.plot_window_s,
    )
    .end;
    let steady_view = (s0, s1.max(s0 + 2).min(n));
    let t1 = window_steps(n, test.dt, 0.0, cfg.eval.transient_to_s).end;
    let transient = (0, t1.max(2).min(n));
    let mut done = Vec::new();
    // (file, title, model output, legend, time-series window, spectrum window)
    type Comparison<'a> = (
        &'a str,
        &'a str,
        &'a Tensor,
        &'a str,
        (usize, usize),
        (usize, usize),
    );
    let figures: [Comparison<'_>; 4] = [
        (
            "ae_steady.png",
            "True vs autoencoder, steady state",
            &preds.autoencoder,
            "autoencoder",
            steady_view,
            (s0, n),
        ),
        (
            "ae_transient.png",
            "True vs autoencoder, initial transient",
            &preds.autoencoder,
            "autoencoder",
            transient,
            transient,
        ),
        (
            "rom_steady.png",
            "True vs ROM (free run), steady state",
            &preds.rom,
            "ROM",
            steady_view,
            (s0, n),
        ),
        (
            "rom_transient.png",
            "True vs ROM (free run), initial transient",
            &preds.rom,
            "ROM",
            transient,
            transient,
        ),
    ];
    for (file, title, model, label, window, spectrum) in figures {
        let r = comparison_figure(
            &out.join(file),
            &format!("{title} — held-out case {}", test.name),
            &test.response,
            model,
            label,
            dof_names,
            test.dt,
            window,
            spectrum,
        );
        done.push(Figure {
            file: file.to_string(),
            error: r.err().map(|e| e.to_string()),
        });
    }
    let r = loss_figure(
        &out.join("loss.png"),
        &summary.ae_history,
        &summary.lstm_history,
    );
    done.push(Figure {
        file: "loss.png".to_string(),
        error: r.err().map(|e| e.to_string()),
    });
    done
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spectrum_finds_a_sine() {
        // A 2 Hz sine of amplitude 3 sampled at 50 Hz for 10 s: the peak is at 2 Hz, height 3.
        let x: Vec<f64> = (0..500)
            .map(|k| 3.0 * (std::f64::consts::TAU * 2.0 * k as f64 * 0.02).sin())
            .collect();
        let s = amplitude_spectrum(&x, 0.02, 5.0);
        let peak = s
            .iter()
            .copied()
            .fold((0.0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        assert!(
            (peak.0 - 2.0).abs() < 1e-9 && (peak.1 - 3.0).abs() < 1e-9,
            "{peak:?}"
        );
    }

    #[test]
    fn study_dofs_by_name_or_position() {
        let names = fom_sim::displacement_columns(31);
        assert_eq!(study_dofs(&names), vec![0, 14, 29, 31, 45, 60]);
        let names = fom_sim::displacement_columns(5);
        assert_eq!(study_dofs(&names), vec![0, 2, 4, 5, 7, 9]);
    }
}
