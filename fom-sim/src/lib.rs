//! fom-sim: the full-order model of a monopile on nonlinear p-y soil springs.
//!
//! The pipeline, one module per step:
//! - [`model`]: the TOML model file (pile, soil, damping, solver) with defaults and validation;
//! - [`beam`]: two-node Timoshenko / Bernoulli-Euler element matrices in one bending plane;
//! - [`soil`]: p-y backbones (API sand, Matlock clay, tables, linear), Masing hysteresis;
//! - [`assembly`]: numbering, banded beam stiffness and mass, nodal springs;
//! - [`band`]: symmetric banded LDLᵀ, the only linear solver the runs need;
//! - [`newton`]: full Newton-Raphson with the springs' consistent tangent;
//! - [`integrator`]: Newmark / HHT-α / generalised-α stepping with cut-back;
//! - [`simulate`](mod@simulate): the dynamic run ([`simulate()`], [`simulate_with`]);
//! - [`pushover`]: the static, load-controlled solver;
//! - [`failure`]: the failure criterion both solvers share (mudline displacement > 0.1 D);
//! - [`modes`]: natural frequencies and mode shapes on the initial soil tangent;
//! - [`io`]: load-history and response files; [`error`]: the error type.
//!
//! Around the solver:
//! - [`loads`]: synthetic mudline load cases (wind, waves, turbine), the twelve presets,
//!   OpenFAST import, [`read_any`] and the benchmark's seeded history
//!   [`operational_loads`];
//! - [`dataset`]: the training-data pipeline (case folders, manifest, resume, shards);
//! - [`plot`]: PNG plots of load histories.

pub mod assembly;
pub mod band;
pub mod beam;
pub mod dataset;
pub mod error;
pub mod failure;
pub mod integrator;
pub mod io;
pub mod loads;
pub mod model;
pub mod modes;
pub mod newton;
pub mod plot;
pub mod pushover;
pub mod simulate;
pub mod soil;

pub use dataset::{DatasetOptions, Manifest};
pub use error::{Error, Result};
pub use io::{atomic_write, displacement_columns, LoadHistory, Response};
pub use loads::{operational_loads, read_any, CaseParams, CaseSpec, CaseTable};
pub use model::Model;
pub use simulate::{simulate, simulate_with, Options, Outputs, Stats};
