//! The crate's one error type.

use std::path::{Path, PathBuf};

/// Everything that can go wrong in rom-train's library.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A dataset, load history or response is malformed (message says which case and why).
    #[error("bad data: {0}")]
    Data(String),
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// fom-sim could not read or write one of its formats.
    #[error(transparent)]
    Fom(#[from] fom_sim::Error),
    /// The configuration file is invalid.
    #[error("config: {0}")]
    Config(String),
    /// Training produced a non-finite loss; the last good checkpoint is kept.
    #[error("training diverged: {0}")]
    Diverged(String),
    /// A model or checkpoint file is unusable.
    #[error("model: {0}")]
    Model(String),
}

impl Error {
    /// An [`Error::Io`] for `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
