//! The one error type of fom-sim's library: every variant names the file, line or field at fault.

use std::path::PathBuf;

/// Everything that can go wrong in fom-sim, with the context a user needs to fix it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
    /// A data file (CSV, NPY, OpenFAST output) has bad content at a line.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number (0 when the problem is the file as a whole).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A model or case file (TOML) cannot be parsed.
    #[error("{path}: {message}")]
    Toml {
        /// The file.
        path: PathBuf,
        /// The parser's message, which names line, column and key.
        message: String,
    },
    /// A parameter is out of range or inconsistent with another.
    #[error("invalid `{field}`: {message}")]
    Invalid {
        /// The parameter, as a dotted TOML path (e.g. `pile.wall_thickness`).
        field: String,
        /// What is wrong.
        message: String,
    },
    /// The nonlinear solver did not converge even after cutting the step back.
    #[error("{0}")]
    NoConvergence(String),
    /// One case of a dataset failed; `source` says why.
    #[error("case `{name}`: {source}")]
    Case {
        /// The case name.
        name: String,
        /// What went wrong.
        #[source]
        source: Box<Error>,
    },
}

impl Error {
    /// Shorthand for [`Error::Invalid`].
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Invalid {
            field: field.into(),
            message: message.into(),
        }
    }

    /// Shorthand for [`Error::Parse`].
    pub fn parse(path: impl Into<PathBuf>, line: usize, message: impl Into<String>) -> Self {
        Error::Parse {
            path: path.into(),
            line,
            message: message.into(),
        }
    }

    /// Shorthand for [`Error::Io`].
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

/// fom-sim's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
