//! The workspace's one plotting setup, and fom-sim's PNG plot of mudline load histories (for
//! the README and quick looks: one column per case, one row per channel, fx, fy in MN; mx, my
//! in MN·m).
//!
//! Every plot of the workspace (this crate's and rom-train's report figures) draws with
//! plotters' pure-Rust bitmap backend and renders text with `ab_glyph` in the font bundled
//! here, DejaVu Sans 2.37 (`fom-sim/assets/DejaVuSans.ttf`, Bitstream Vera licence in
//! `fom-sim/assets/DejaVuSans.LICENSE`). No system library or installed font is involved, so a
//! machine with only Rust draws the same pixels. Call [`register_font`] before drawing text and
//! name [`FONT_FAMILY`] in text styles.

use std::path::Path;

use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::io::{LoadHistory, LOAD_CHANNELS};

/// The bundled TrueType font (DejaVu Sans 2.37).
const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The family name text styles use; [`register_font`] maps it to the bundled font.
pub const FONT_FAMILY: &str = "sans-serif";

/// Registers the bundled font with plotters as [`FONT_FAMILY`], once per process (later calls
/// return the first call's outcome). Every function that draws text calls it first.
///
/// # Errors
/// [`Error::Invalid`] (field `font`) if the bundled font cannot be parsed, which would mean a
/// corrupted build.
pub fn register_font() -> Result<()> {
    static REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(Error::invalid(
            "font",
            "the bundled DejaVu Sans could not be parsed",
        ))
    }
}

/// Plots the four channels of each `(title, history)` side by side into a PNG of
/// `width × height` pixels, written atomically.
pub fn plot_loads(
    path: &Path,
    cases: &[(&str, &LoadHistory)],
    width: u32,
    height: u32,
) -> Result<()> {
    if cases.is_empty() {
        return Err(Error::invalid("plot", "no cases to plot"));
    }
    register_font()?;
    let err = |e: String| Error::io(path, std::io::Error::other(e));
    // plotters writes the file itself; give it a temporary name and rename, like atomic_write.
    let tmp = path.with_extension("tmp.png");
    {
        let root = BitMapBackend::new(&tmp, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let columns = root.split_evenly((1, cases.len()));
        for (col, (title, h)) in columns.iter().zip(cases) {
            let col = col
                .titled(title, (FONT_FAMILY, 22))
                .map_err(|e| err(e.to_string()))?;
            let rows = col.split_evenly((4, 1));
            for (c, (area, name)) in rows.iter().zip(LOAD_CHANNELS).enumerate() {
                let data = h.channels()[c];
                let scale = 1e-6;
                let (lo, hi) = data.iter().fold((f64::MAX, f64::MIN), |(a, b), &v| {
                    (a.min(v * scale), b.max(v * scale))
                });
                let pad = ((hi - lo) * 0.05).max(1e-3);
                let t1 = h.duration();
                let mut chart = ChartBuilder::on(area)
                    .margin(6)
                    .x_label_area_size(if c == 3 { 36 } else { 20 })
                    .y_label_area_size(70)
                    .build_cartesian_2d(0.0..t1, (lo - pad)..(hi + pad))
                    .map_err(|e| err(e.to_string()))?;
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
                    .label_style((FONT_FAMILY, 13))
                    .light_line_style(WHITE)
                    .draw()
                    .map_err(|e| err(e.to_string()))?;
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

    /// Dark pixels (every channel below 100) of an RGB buffer.
    fn dark_pixels(rgb: &[u8]) -> usize {
        rgb.chunks_exact(3)
            .filter(|p| p.iter().all(|&c| c < 100))
            .count()
    }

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
        assert!(plot_loads(&p, &[], 10, 10).is_err());
    }

    #[test]
    fn the_bundled_font_draws_glyphs() {
        // Text drawn in the bundled font leaves dark pixels where the glyphs are; the same
        // area without text stays white. Independent of any font installed on the machine.
        register_font().unwrap();
        let (w, h) = (200u32, 60u32);
        let draw = |text: &str| {
            let mut buf = vec![0u8; (w * h * 3) as usize];
            {
                let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
                root.fill(&WHITE).unwrap();
                root.draw(&Text::new(
                    text.to_string(),
                    (10, 10),
                    (FONT_FAMILY, 30).into_font().color(&BLACK),
                ))
                .unwrap();
                root.present().unwrap();
            }
            buf
        };
        assert!(dark_pixels(&draw("fx (MN)")) > 50);
        assert_eq!(dark_pixels(&draw("")), 0);
    }
}
