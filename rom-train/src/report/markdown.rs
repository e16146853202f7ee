//! The report's text: `report.md` (fidelity table, cost, free-run ablation, figures) and the
//! one-paragraph headline the pipeline prints, both from the [`Metrics`].

use std::fmt::Write as _;

use crate::config::LatentTargets;
use crate::evaluate::windows::WindowNmse;
use crate::report::dof_spread::spread;
use crate::report::figures::Figure;
use crate::report::metrics::{EmbeddedResult, Metrics};

/// A percentage with three decimals, or two significant digits below 0.01 %.
pub fn pct(v: f64) -> String {
    let decimals = if v.is_finite() && v > 0.0 && v < 0.01 {
        (1 - v.log10().floor() as i64) as usize
    } else {
        3
    };
    format!("{v:.decimals$} %")
}

/// The report's Markdown.
pub fn markdown(m: &Metrics, figures: &[Figure]) -> String {
    let h = &m.held_out;
    let mut s = String::new();
    let _ = writeln!(s, "# ssi-rom: AE + LSTM reduced-order model report\n");
    let _ = writeln!(
        s,
        "Data: {}. Trained on {} cases, tested on the held-out case `{}` ({:.0} s).\n",
        m.data_source,
        m.train_cases.len(),
        h.case,
        h.duration_s
    );
    let _ = writeln!(
        s,
        "## Fidelity on the held-out case (NMSE, mean over DOFs)\n"
    );
    let ev = &m.config.eval;
    let _ = writeln!(
        s,
        "| model | steady state (t ≥ {} s) | transient (t < {} s) | transient after the onset ({} ≤ t < {} s) |",
        ev.steady_from_s, ev.transient_to_s, ev.onset_s, ev.transient_to_s
    );
    let _ = writeln!(s, "|---|---|---|---|");
    let mut row = |name: &str, w: &WindowNmse| {
        let _ = writeln!(
            s,
            "| {name} | {} | {} | {} |",
            pct(w.steady.mean_percent),
            pct(w.transient.mean_percent),
            pct(w.after_onset.mean_percent)
        );
    };
    row(
        "decoder bound: best latent found per snapshot (a floor for any latent predictor)",
        &h.decoder_bound,
    );
    row(
        "autoencoder alone (the encoder's latent; the study's reference)",
        &h.autoencoder,
    );
    row("ROM, host f64 (free run)", &h.rom);
    for e in &m.embedded {
        row(
            &format!("ROM, rom-infer {} ({} B)", e.precision, e.bytes),
            &e.rom,
        );
    }
    for b in &h.baselines {
        row(
            &format!("baseline: {} (same training cases)", b.model),
            &b.nmse,
        );
    }

    let (best, best_v) = h.winner();
    let _ = writeln!(
        s,
        "\nLowest steady-state NMSE among the ROM (host f64) and the baselines: **{best}** ({}).",
        pct(best_v)
    );
    if m.inertia_correction {
        let _ = writeln!(
            s,
            "\nThe ROM adds the pile's quasi-static inertia, `−K0⁻¹ M K0⁻¹ B · F̈` from the \
             dataset's FOM model (not fitted); its autoencoder and LSTM model the responses less \
             it. `static cubic … + inertia` is the static map with the same correction."
        );
    }
    if let Some(f) = h.outside_envelope {
        let _ = writeln!(
            s,
            "\n{} of the held-out loads' samples lie outside the model's training envelope \
             (Mahalanobis distance beyond the training maximum, or a channel beyond its \
             training range): there the ROM extrapolates.",
            pct(100.0 * f)
        );
    }
    let _ = writeln!(
        s,
        "\nStudy (Keras, its own data): 1.87 % steady state. Target here: ≤ 0.5 %.\n"
    );
    precision_section(&mut s, m);
    if !m.other_held_out.is_empty() {
        let _ = writeln!(
            s,
            "## Generalisation: other held-out cases (never trained on)\n"
        );
        let _ = writeln!(
            s,
            "Free-run NMSE, steady state (t ≥ {} s) / after the onset ({} ≤ t < {} s), of every \
             model on the held-out cases besides `{}`: for a fom-sim suite, the \
             out-of-distribution presets `ood-*`, from load generators never used for training \
             (fom-sim/LOADS.md).\n",
            ev.steady_from_s, ev.onset_s, ev.transient_to_s, h.case
        );
        let mut header = "| case | ROM | autoencoder alone |".to_string();
        let mut rule = "|---|---|---|".to_string();
        for b in &h.baselines {
            header += &format!(" {} |", b.model);
            rule += "---|";
        }
        let _ = writeln!(
            s,
            "{header} lowest steady | outside envelope |\n{rule}---|---|"
        );
        for c in &m.other_held_out {
            let both = |w: &WindowNmse| {
                format!(
                    "{} / {}",
                    pct(w.steady.mean_percent),
                    pct(w.after_onset.mean_percent)
                )
            };
            let mut line = format!(
                "| {} | {} | {} |",
                c.case,
                both(&c.rom),
                both(&c.autoencoder)
            );
            for b in &c.baselines {
                line += &format!(" {} |", both(&b.nmse));
            }
            let env = c
                .outside_envelope
                .map_or_else(|| "–".to_string(), |f| pct(100.0 * f));
            let _ = writeln!(s, "{line} {} | {env} |", c.winner().0);
        }
        let _ = writeln!(
            s,
            "\n*outside envelope*: share of the case's load samples outside the ROM's training \
             envelope, where the ROM extrapolates; the baselines are fitted on the same loads."
        );
        let _ = writeln!(s);
    }
    spread_section(&mut s, m);
    if let Some(ts) = &m.training.targets {
        let _ = writeln!(s, "## LSTM targets\n");
        let kind = match ts.targets {
            LatentTargets::Encoder => "the encoder's latents",
            LatentTargets::Decoder => "the decoder's best latents near the encoder's",
        };
        let _ = writeln!(
            s,
            "The LSTM was trained on {kind} ({} training snapshots). Mean squared \
             reconstruction error in the autoencoder's normalised output space: encoder's \
             latents {:.3e}, targets {:.3e}; roughness (mean squared second difference, raw \
             latent units): encoder's latents {:.3e}, targets {:.3e}; RMS distance of the \
             targets from the encoder's latents {:.3e}; derived in {:.1} s wall.\n",
            ts.snapshots,
            ts.encoded_error,
            ts.target_error,
            ts.encoded_roughness,
            ts.target_roughness,
            ts.rms_shift,
            m.training.targets_seconds
        );
    }
    let _ = writeln!(s, "## Cost\n");
    let _ = writeln!(
        s,
        "Wall time on this (shared) machine, and the process's own on-CPU time, which other \
         users' load does not inflate.\n"
    );
    let _ = writeln!(s, "| stage | wall | on-CPU |");
    let _ = writeln!(s, "|---|---|---|");
    let t = &m.training;
    // (stage, wall, on-CPU, unit scale, unit)
    let mut rows = vec![
        (
            format!(
                "autoencoder training ({} epochs, best {})",
                t.ae_history.len(),
                t.ae_best_epoch + 1
            ),
            t.ae_seconds,
            t.ae_cpu_seconds,
            1.0,
            "s",
        ),
        (
            format!(
                "LSTM training ({} epochs, best {})",
                t.lstm_history.len(),
                t.lstm_best_epoch + 1
            ),
            t.lstm_seconds,
            t.lstm_cpu_seconds,
            1.0,
            "s",
        ),
        (
            format!("ROM prediction, host f64, {:.0} s", h.duration_s),
            h.predict_seconds,
            h.predict_cpu_seconds,
            1e3,
            "ms",
        ),
    ];
    rows.extend(m.embedded.iter().map(|e| {
        (
            format!(
                "ROM prediction, rom-infer {}, {:.0} s",
                e.precision, h.duration_s
            ),
            e.predict_seconds,
            e.predict_cpu_seconds,
            1e3,
            "ms",
        )
    }));
    for (stage, wall, cpu, scale, unit) in rows {
        let _ = writeln!(
            s,
            "| {stage} | {:.1} {unit} | {:.1} {unit} |",
            wall * scale,
            cpu * scale
        );
    }
    if let Some(f) = m.fom_seconds {
        let _ = writeln!(s, "| FOM (fom-sim), {:.0} s | {:.1} s | |", h.duration_s, f);
    }
    if !h.baselines.is_empty() {
        let _ = writeln!(
            s,
            "| fitting the {} baselines | {:.1} s | |",
            h.baselines.len(),
            m.baselines_seconds
        );
    }
    let _ = writeln!(s, "| whole pipeline | {:.1} s | |", m.pipeline_seconds);
    for e in &m.embedded {
        let _ = writeln!(
            s,
            "\nrom-infer {}: largest |embedded − host| = {:.3e} m.",
            e.precision, e.max_abs_diff_vs_host_m
        );
    }
    if !m.ablation.is_empty() {
        let _ = writeln!(
            s,
            "\n## Ablation: what each training measure buys (same autoencoder)\n"
        );
        let others: Vec<&str> = m.other_held_out.iter().map(|c| c.case.as_str()).collect();
        let mut header = format!(
            "| LSTM training | {} steady | transient | after the onset |",
            h.case
        );
        let mut rule = "|---|---|---|---|".to_string();
        for c in &others {
            header += &format!(" {c} steady |");
            rule += "---|";
        }
        let _ = writeln!(
            s,
            "{header} best epoch | wall | on-CPU |\n{rule}---|---|---|"
        );
        for v in &m.ablation {
            let mut line = format!(
                "| {}: {} | {} | {} | {} |",
                v.name,
                v.description,
                pct(v.rom.steady.mean_percent),
                pct(v.rom.transient.mean_percent),
                pct(v.rom.after_onset.mean_percent),
            );
            for c in &others {
                let cell = v
                    .other_held_out
                    .iter()
                    .find(|o| o.case == *c)
                    .map_or_else(|| "–".to_string(), |o| pct(o.nmse.steady.mean_percent));
                line += &format!(" {cell} |");
            }
            let _ = writeln!(
                s,
                "{line} {} | {:.1} s | {:.1} s |",
                v.best_epoch + 1,
                v.lstm_seconds,
                v.lstm_cpu_seconds
            );
        }
        for (i, b) in h.baselines.iter().enumerate() {
            let mut row = format!(
                "| baseline: {} | {} | {} | {} |",
                b.model,
                pct(b.nmse.steady.mean_percent),
                pct(b.nmse.transient.mean_percent),
                pct(b.nmse.after_onset.mean_percent)
            );
            for c in &m.other_held_out {
                let cell = c
                    .baselines
                    .get(i)
                    .map_or_else(|| "–".to_string(), |o| pct(o.nmse.steady.mean_percent));
                row += &format!(" {cell} |");
            }
            let _ = writeln!(s, "{row} | | |");
        }
    }
    let _ = writeln!(s, "\n## Figures\n");
    for f in figures {
        let file = &f.file;
        match &f.error {
            None => {
                let _ = writeln!(s, "![{file}]({file})\n");
            }
            Some(e) => {
                let _ = writeln!(s, "- `{file}` could not be drawn: {e}\n");
            }
        }
    }
    s
}

/// The steady-state error of the ROM and the baselines on every held-out case summarised over
/// the DOFs ([`dof_spread`]): mean (the headline), median, pooled, and the ROM's worst DOF with
/// its standard deviation and RMS error. Nothing when the metrics carry no standard deviations.
fn spread_section(s: &mut String, m: &Metrics) {
    let cases: Vec<&crate::evaluate::score::CaseEval> = std::iter::once(&m.held_out)
        .chain(&m.other_held_out)
        .collect();
    let rows: Vec<_> = cases
        .iter()
        .filter_map(|c| {
            spread(&c.rom.steady, &c.steady_std_m, &c.rom_steady_offset_m).map(|r| (c, r))
        })
        .collect();
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        s,
        "## Where the error sits: steady state over the DOFs
"
    );
    let _ = writeln!(
        s,
        "The NMSE above is the mean over the DOFs of each DOF's squared error over its own \
         variance, so a DOF that hardly moves (near the pile's pivot) weighs as much as the \
         pile head. Here beside it: the median over the DOFs, the *pooled* NMSE (the squared \
         error of all DOFs over all their variance, i.e. weighted by variance), and the ROM's \
         worst DOF with its standard deviation relative to the largest DOF's and the ROM's \
         RMS error there. *Offset*: the part of the ROM's mean that a constant offset per DOF \
         accounts for (each DOF's NMSE is exactly its offset's square plus the variance of its \
         error, over its variance), so a large offset share is a displacement the ROM \
         misplaces for good, not a dynamic it misses. The targets are set on the mean.\n"
    );
    let mut header =
        "| case | ROM mean | of it, offset | ROM median | ROM pooled | ROM's worst DOF: NMSE, σ / largest σ, RMS error |"
            .to_string();
    let mut rule = "|---|---|---|---|---|---|".to_string();
    for b in &m.held_out.baselines {
        header += &format!(" {}: mean / median / pooled |", b.model);
        rule += "---|";
    }
    let _ = writeln!(s, "{header}\n{rule}");
    for (c, r) in rows {
        let w = &r.worst;
        let name = m
            .dof_names
            .get(w.index)
            .map_or_else(|| format!("DOF {}", w.index + 1), Clone::clone);
        let mut line = format!(
            "| {} | {} | {} | {} | {} | {name}: {}, {:.4}, {:.2} µm |",
            c.case,
            pct(r.mean_percent),
            r.offset_percent.map_or_else(|| "–".to_string(), pct),
            pct(r.median_percent),
            pct(r.pooled_percent),
            pct(w.nmse_percent),
            w.std_ratio,
            1e6 * w.rms_error_m
        );
        for b in &c.baselines {
            let cell = spread(&b.nmse.steady, &c.steady_std_m, &[]).map_or_else(
                || "–".to_string(),
                |r| {
                    format!(
                        "{} / {} / {}",
                        pct(r.mean_percent),
                        pct(r.median_percent),
                        pct(r.pooled_percent)
                    )
                },
            );
            line += &format!(" {cell} |");
        }
        let _ = writeln!(s, "{line}");
    }
    let _ = writeln!(s);
}

/// The accuracy target for a fixed-point or int8 file: its steady-state NMSE at most this many
/// percentage points above the f32 file's, on every held-out case.
pub const PRECISION_TARGET_POINTS: f64 = 0.05;

/// Per precision: the largest steady-state excess over the f32 file (percentage points) over
/// the held-out case and the other held-out cases, and whether it meets
/// [`PRECISION_TARGET_POINTS`]. Empty when the f32 file was not scored. A case missing from
/// one file's results (a `metrics.json` of an older run) is not compared.
pub fn precision_excess(m: &Metrics) -> Vec<(String, f64, bool)> {
    let Some(f32_run) = m.embedded.iter().find(|e| e.precision == "f32") else {
        return Vec::new();
    };
    m.embedded
        .iter()
        .filter(|e| e.precision != "f32")
        .map(|e| {
            let worst = worst_excess(f32_run, e);
            (e.precision.clone(), worst, worst <= PRECISION_TARGET_POINTS)
        })
        .collect()
}

/// The largest steady-state NMSE of `e` minus that of `reference` (percentage points) over
/// the held-out case and the other held-out cases both were scored on; NaN if any is NaN.
fn worst_excess(reference: &EmbeddedResult, e: &EmbeddedResult) -> f64 {
    let mut worst = e.rom.steady.mean_percent - reference.rom.steady.mean_percent;
    for c in &e.other_held_out {
        if let Some(r) = reference.other_held_out.iter().find(|r| r.case == c.case) {
            let d = c.nmse.steady.mean_percent - r.nmse.steady.mean_percent;
            // NaN propagates as a miss rather than vanishing in `max`.
            if !worst.is_nan() && (d.is_nan() || d > worst) {
                worst = d;
            }
        }
    }
    worst
}

/// The table of the exported files by precision: steady-state NMSE on each held-out case,
/// file size, and the accuracy target against f32.
fn precision_section(s: &mut String, m: &Metrics) {
    if m.embedded.is_empty() {
        not_exported(s, m);
        return;
    }
    let _ = writeln!(s, "## rom-infer by precision (steady-state NMSE)\n");
    let _ = writeln!(
        s,
        "Each exported file run by rom-infer's engine on the host; for fixed16 and fixed8 \
         that is the target's integer arithmetic bit for bit (rom-infer's QEMU check). \
         Instructions per step are not measured here: they come from the QEMU check \
         (`rom-infer/firmware/check.sh`, figures in rom-infer's README).\n"
    );
    let mut header = format!("| precision | file size | `{}` |", m.held_out.case);
    let mut rule = "|---|---|---|".to_string();
    for c in &m.other_held_out {
        header += &format!(" `{}` |", c.case);
        rule += "---|";
    }
    let _ = writeln!(s, "{header}\n{rule}");
    for e in &m.embedded {
        let mut row = format!(
            "| {} | {} B | {} |",
            e.precision,
            e.bytes,
            pct(e.rom.steady.mean_percent)
        );
        for c in &m.other_held_out {
            let v = e
                .other_held_out
                .iter()
                .find(|o| o.case == c.case)
                .map_or("–".to_string(), |o| pct(o.nmse.steady.mean_percent));
            row += &format!(" {v} |");
        }
        let _ = writeln!(s, "{row}");
    }
    let excess = precision_excess(m);
    if !excess.is_empty() {
        let _ = writeln!(
            s,
            "\nTarget: steady-state NMSE at most {PRECISION_TARGET_POINTS} points above f32 on \
             every held-out case."
        );
        for (name, worst, met) in excess {
            let _ = writeln!(
                s,
                "- {name}: worst excess over f32 {worst:+.4} points — {}",
                if met { "met" } else { "**missed**" }
            );
        }
    }
    not_exported(s, m);
    let _ = writeln!(s);
}

/// The precisions without a file, and why.
fn not_exported(s: &mut String, m: &Metrics) {
    for n in &m.not_exported {
        let _ = writeln!(
            s,
            "
No {} file: {}.",
            n.precision, n.reason
        );
    }
}

/// The one-paragraph headline printed at the end of the pipeline.
pub fn headline(m: &Metrics) -> String {
    let h = &m.held_out;
    let mut s = format!(
        "held-out `{}`: ROM NMSE steady {:.3} % (autoencoder alone {:.3} %, decoder bound {:.4} %), \
         transient {:.3} %; \
         training AE {:.1} s + LSTM {:.1} s wall ({:.1} s + {:.1} s on-CPU); \
         ROM prediction of {:.0} s: host {:.1} ms ({:.1} ms on-CPU)",
        h.case,
        h.rom.steady.mean_percent,
        h.autoencoder.steady.mean_percent,
        h.decoder_bound.steady.mean_percent,
        h.rom.transient.mean_percent,
        m.training.ae_seconds,
        m.training.lstm_seconds,
        m.training.ae_cpu_seconds,
        m.training.lstm_cpu_seconds,
        h.duration_s,
        h.predict_seconds * 1e3,
        h.predict_cpu_seconds * 1e3
    );
    for e in &m.embedded {
        let _ = write!(
            s,
            ", rom-infer {} {:.1} ms ({:.1} ms on-CPU, NMSE {:.3} %)",
            e.precision,
            e.predict_seconds * 1e3,
            e.predict_cpu_seconds * 1e3,
            e.rom.steady.mean_percent
        );
    }
    for (name, worst, met) in precision_excess(m) {
        let _ = write!(
            s,
            "; {name} vs f32 (≤ {PRECISION_TARGET_POINTS} points): {worst:+.4} points, {}",
            if met { "met" } else { "missed" }
        );
    }
    if let Some(f) = m.fom_seconds {
        let _ = write!(s, "; FOM {f:.1} s");
    }
    if !h.baselines.is_empty() {
        let _ = write!(s, "; baselines steady:");
        for b in &h.baselines {
            let _ = write!(s, " {} {:.4} %,", b.model, b.nmse.steady.mean_percent);
        }
        let (best, v) = h.winner();
        let _ = write!(s, " best on `{}`: {best} ({v:.4} %)", h.case);
    }
    if !m.other_held_out.is_empty() {
        let rom_wins = m
            .other_held_out
            .iter()
            .filter(|c| c.winner().0 == "ROM")
            .count();
        let worst = m.other_held_out.iter().max_by(|a, b| {
            a.rom
                .steady
                .mean_percent
                .total_cmp(&b.rom.steady.mean_percent)
        });
        let _ = write!(
            s,
            "; other held-out cases: ROM best on {rom_wins} of {}",
            m.other_held_out.len()
        );
        if let Some(w) = worst {
            let _ = write!(
                s,
                ", ROM worst steady {:.4} % (`{}`, {} there: {:.4} %)",
                w.rom.steady.mean_percent,
                w.case,
                w.winner().0,
                w.winner().1
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentages_keep_two_significant_digits_when_small() {
        assert_eq!(pct(0.129), "0.129 %");
        assert_eq!(pct(18.4931), "18.493 %");
        assert_eq!(pct(0.0005), "0.00050 %");
        assert_eq!(pct(0.0042), "0.0042 %");
        assert_eq!(pct(0.0), "0.000 %");
        assert_eq!(pct(f64::NAN), "NaN %");
    }

    /// An embedded result with the given steady-state NMSE on the held-out case and on
    /// named other cases.
    fn run(steady: f64, others: &[(&str, f64)]) -> EmbeddedResult {
        let n = |v: f64| crate::evaluate::nmse::Nmse {
            mean_percent: v,
            per_dof_percent: vec![Some(v)],
            start: 0,
            end: 1,
        };
        let w = |v: f64| WindowNmse {
            steady: n(v),
            transient: n(99.0),
            after_onset: n(99.0),
        };
        EmbeddedResult {
            precision: "x".into(),
            bytes: 1,
            rom: w(steady),
            max_abs_diff_vs_host_m: 0.0,
            predict_seconds: 0.0,
            predict_cpu_seconds: 0.0,
            other_held_out: others
                .iter()
                .map(|(c, v)| crate::report::metrics::CaseNmse {
                    case: (*c).into(),
                    nmse: w(*v),
                })
                .collect(),
        }
    }

    #[test]
    fn the_excess_over_f32_is_the_worst_case_and_nan_is_a_miss() {
        let f32_run = run(0.10, &[("a", 0.20), ("b", 0.30)]);
        // Held-out +0.01, a +0.04, b −0.1: the worst is case a, steady windows only.
        let e = run(0.11, &[("a", 0.24), ("b", 0.20)]);
        assert!((worst_excess(&f32_run, &e) - 0.04).abs() < 1e-12);
        // Better than f32 everywhere: negative.
        let e = run(0.05, &[("a", 0.10), ("b", 0.10)]);
        assert!((worst_excess(&f32_run, &e) + 0.05).abs() < 1e-12);
        // A case the reference lacks is not compared; one only the reference has is ignored.
        let e = run(0.10, &[("c", 5.0), ("a", 0.21)]);
        assert!((worst_excess(&f32_run, &e) - 0.01).abs() < 1e-12);
        // NaN anywhere, first or later, is NaN (so `met`, a `<=`, is false).
        for e in [
            run(f64::NAN, &[("a", 0.20)]),
            run(0.10, &[("a", f64::NAN), ("b", 0.30)]),
        ] {
            let w = worst_excess(&f32_run, &e);
            assert!(w.is_nan(), "{w}");
        }
    }
}
