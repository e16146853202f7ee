//! PNG plots of mudline load histories (for the README and quick looks): one column per
//! case, one row per channel (fx, fy in MN; mx, my in MN·m).
//!
//! Text (titles, axis labels) is drawn with a TrueType font found on the system, by default
//! DejaVu Sans (Debian package `fonts-dejavu-core`); `FOM_SIM_FONT` names another `.ttf`.
//! Without a font the plot is drawn without text rather than failing.

use std::path::Path;

use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::io::{LoadHistory, LOAD_CHANNELS};

const FONT_CANDIDATES: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

/// Registers a font for plotters' `sans-serif` once; true when text can be drawn.
fn font_available() -> bool {
    static FONT: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *FONT.get_or_init(|| {
        let from_env = std::env::var("FOM_SIM_FONT").ok();
        let paths = from_env.iter().map(String::as_str).chain(FONT_CANDIDATES);
        for p in paths {
            if let Ok(bytes) = std::fs::read(p) {
                // plotters keeps fonts for the life of the process.
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

/// Plots the four channels of each `(title, history)` side by side into a PNG of
/// `width × height` pixels. Returns whether text could be drawn (see the module docs).
pub fn plot_loads(
    path: &Path,
    cases: &[(&str, &LoadHistory)],
    width: u32,
    height: u32,
) -> Result<bool> {
    let text = font_available();
    draw(path, cases, (width, height), text)?;
    Ok(text)
}

/// Draws the plot, with text or without.
fn draw(
    path: &Path,
    cases: &[(&str, &LoadHistory)],
    (width, height): (u32, u32),
    text: bool,
) -> Result<()> {
    if cases.is_empty() {
        return Err(Error::invalid("plot", "no cases to plot"));
    }
    let err = |e: String| Error::io(path, std::io::Error::other(e));
    // plotters writes the file itself; give it a temporary name and rename, like atomic_write.
    let tmp = path.with_extension("tmp.png");
    {
        let root = BitMapBackend::new(&tmp, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let columns = root.split_evenly((1, cases.len()));
        for (col, (title, h)) in columns.iter().zip(cases) {
            let col = if text {
                col.titled(title, ("sans-serif", 22))
                    .map_err(|e| err(e.to_string()))?
            } else {
                col.clone()
            };
            let rows = col.split_evenly((4, 1));
            for (c, (area, name)) in rows.iter().zip(LOAD_CHANNELS).enumerate() {
                let data = h.channels()[c];
                let scale = 1e-6;
                let (lo, hi) = data.iter().fold((f64::MAX, f64::MIN), |(a, b), &v| {
                    (a.min(v * scale), b.max(v * scale))
                });
                let pad = ((hi - lo) * 0.05).max(1e-3);
                let t1 = h.duration();
                let mut chart = ChartBuilder::on(area);
                chart.margin(6);
                if text {
                    chart
                        .x_label_area_size(if c == 3 { 36 } else { 20 })
                        .y_label_area_size(70);
                }
                let mut chart = chart
                    .build_cartesian_2d(0.0..t1, (lo - pad)..(hi + pad))
                    .map_err(|e| err(e.to_string()))?;
                if text {
                    let unit = if c < 2 { "MN" } else { "MN·m" };
                    chart
                        .configure_mesh()
                        .y_desc(format!("{name} ({unit})"))
                        .x_desc(if c == 3 { "t (s)" } else { "" })
                        .x_label_formatter(&|v| format!("{v:.0}"))
                        .y_label_formatter(&|v| match v.abs() {
                            a if a >= 10.0 => format!("{v:.0}"),
                            a if a >= 1.0 => format!("{v:.1}"),
                            _ => format!("{v:.3}"),
                        })
                        .y_labels(6)
                        .label_style(("sans-serif", 13))
                        .light_line_style(WHITE)
                        .draw()
                        .map_err(|e| err(e.to_string()))?;
                } else {
                    chart
                        .configure_mesh()
                        .disable_x_mesh()
                        .disable_y_mesh()
                        .x_labels(0)
                        .y_labels(0)
                        .draw()
                        .map_err(|e| err(e.to_string()))?;
                }
                let colour = [BLUE, RED, GREEN, MAGENTA][c];
                chart
                    .draw_series(LineSeries::new(
                        h.time.iter().zip(data).map(|(&t, &v)| (t, v * scale)),
                        &colour,
                    ))
                    .map_err(|e| err(e.to_string()))?;
            }
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_a_png() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("loads.png");
        let h = crate::loads::generate(&crate::loads::CaseParams {
            duration: 10.0,
            ..Default::default()
        })
        .unwrap();
        plot_loads(&p, &[("a", &h), ("b", &h)], 400, 300).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(!dir.path().join("loads.tmp.png").exists());
        // A machine without fonts (CI without fonts-dejavu-core) still gets the curves.
        let q = dir.path().join("bare.png");
        draw(&q, &[("a", &h)], (300, 300), false).unwrap();
        assert_eq!(&std::fs::read(&q).unwrap()[1..4], b"PNG");
        assert!(plot_loads(&q, &[], 10, 10).is_err());
    }
}
