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
    /// A parameter is out of range or inconsistent with another. Displayed as
    /// ``[file: ]invalid `field`: [value ]requirement``, e.g.
    /// ``m.toml: invalid `pile.wall_thickness`: -0.08 must be positive``.
    #[error("{}", invalid_text(.file.as_deref(), field, .value.as_deref(), requirement))]
    Invalid {
        /// The file the parameter was read from, when there is one.
        file: Option<PathBuf>,
        /// The parameter, as a dotted TOML path (e.g. `pile.wall_thickness`).
        field: String,
        /// The offending value as written, when one value is at fault.
        value: Option<String>,
        /// What the parameter must satisfy (or, without a value, what is wrong).
        requirement: String,
    },
    /// The nonlinear solver did not converge even after cutting the step back.
    #[error("{0}")]
    NoConvergence(String),
    /// The soil–pile system failed (see [`crate::failure`]): the mudline displacement passed
    /// the limit, so the loads are beyond the foundation's lateral capacity.
    #[error(
        "soil-pile failure at {at}: the mudline lateral displacement {displacement_m:.4} m exceeds \
         the limit 0.1 D = {limit_m:.4} m (the loads are beyond the foundation's lateral capacity)"
    )]
    Failure {
        /// Time or load factor of the first failed state.
        at: crate::failure::Instant,
        /// Mudline lateral displacement |(ux, uy)| of that state (m); NaN for a non-finite one.
        displacement_m: f64,
        /// The limit (m).
        limit_m: f64,
    },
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

fn invalid_text(
    file: Option<&std::path::Path>,
    field: &str,
    value: Option<&str>,
    requirement: &str,
) -> String {
    let file = file
        .map(|f| format!("{}: ", f.display()))
        .unwrap_or_default();
    let value = value.map(|v| format!("{v} ")).unwrap_or_default();
    format!("{file}invalid `{field}`: {value}{requirement}")
}

impl Error {
    /// [`Error::Invalid`] without a single offending value: `message` says what is wrong.
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Invalid {
            file: None,
            field: field.into(),
            value: None,
            requirement: message.into(),
        }
    }

    /// [`Error::Invalid`] for one value that breaks `requirement` (e.g. "must be positive").
    pub fn invalid_value(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        requirement: impl Into<String>,
    ) -> Self {
        Error::Invalid {
            file: None,
            field: field.into(),
            value: Some(value.to_string()),
            requirement: requirement.into(),
        }
    }

    /// Names `path` as the file of an [`Error::Invalid`]; other errors pass unchanged.
    pub fn in_file(self, path: &std::path::Path) -> Self {
        match self {
            Error::Invalid {
                file: None,
                field,
                value,
                requirement,
            } => Error::Invalid {
                file: Some(path.to_path_buf()),
                field,
                value,
                requirement,
            },
            other => other,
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

/// Checks that `value` is finite and greater than zero; the error names `field`.
pub fn positive(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid_value(field, value, "must be positive"))
    }
}

/// Checks that `value` is finite and not negative; the error names `field`.
pub fn non_negative(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid_value(
            field,
            value,
            "must be zero or positive",
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_names_file_field_value_and_requirement() {
        let e = positive("pile.length", -1.0).unwrap_err();
        assert_eq!(e.to_string(), "invalid `pile.length`: -1 must be positive");
        let e = e.in_file(std::path::Path::new("m.toml"));
        assert_eq!(
            e.to_string(),
            "m.toml: invalid `pile.length`: -1 must be positive"
        );
        let Error::Invalid { field, value, .. } = e else {
            panic!("{e:?}")
        };
        assert_eq!(
            (field.as_str(), value.as_deref()),
            ("pile.length", Some("-1"))
        );
        assert!(non_negative("x", 0.0).is_ok() && non_negative("x", f64::NAN).is_err());
        assert!(positive("x", f64::INFINITY).is_err());
        assert_eq!(
            Error::invalid("soil.layers", "at least one layer is needed").to_string(),
            "invalid `soil.layers`: at least one layer is needed"
        );
    }
}
