//! fom-sim: the full-order model of a monopile on nonlinear p-y soil springs.
//!
//! This crate is being built in steps (issue 2: the solver; issue 3: load cases and the
//! dataset pipeline). What exists so far:
//! - [`io`]: the load-history and response file formats shared by the whole toolchain.
//! - [`error`]: the one error type.
//! - [`dataset`]: the training-data pipeline (case folders, manifest, resume, shards).
//! - [`loads`]: synthetic mudline load cases, the twelve presets, OpenFAST import.

pub mod dataset;
pub mod error;
pub mod io;
pub mod loads;

pub use dataset::{DatasetOptions, Manifest};
pub use error::{Error, Result};
pub use io::{atomic_write, displacement_columns, LoadHistory, Response};
pub use loads::{read_any, CaseParams, CaseSpec, CaseTable};
