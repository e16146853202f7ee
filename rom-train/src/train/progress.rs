//! Progress bars of the training stages (one per stage, epochs as steps), drawn on stderr or
//! hidden.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Whether to draw progress bars.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// Draw on stderr.
    Show,
    /// Draw nothing (tests, scripts).
    Hide,
}

/// A bar of `len` epochs named `name`.
pub(crate) fn bar(progress: Progress, len: usize, name: &str) -> ProgressBar {
    let pb = ProgressBar::with_draw_target(
        Some(len as u64),
        match progress {
            Progress::Show => ProgressDrawTarget::stderr(),
            Progress::Hide => ProgressDrawTarget::hidden(),
        },
    );
    let style =
        ProgressStyle::with_template("{prefix:>12} [{bar:30}] epoch {pos}/{len} {msg} (ETA {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> ");
    pb.set_style(style);
    pb.set_prefix(name.to_string());
    pb
}
