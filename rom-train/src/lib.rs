//! # rom-train
//!
//! Trains the ssi-rom reduced-order model of a monopile in nonlinear soil on the host, in
//! f64, measures its fidelity the way the study does, and exports what `rom-infer` runs on
//! the turbine's microcontroller. The arithmetic of the model is the contract in
//! `docs/rom-math.md`.
//!
//! Pipeline: [`data`] (cases, dataset directories, bad-input checks) → [`train`]
//! (normalisation, [`autoencoder`], encoded latents, [`sequence`] LSTM; [`checkpoint`]s and
//! progress; [`state`] is what both stages checkpoint) → [`Rom`] (the host model) →
//! [`metrics`] / [`eval`] (NMSE on the held-out case) and [`bound`] (the decoder bound) →
//! [`export`] (rom-infer model files, embedded engine) → [`report`] (plots) → [`pipeline`]
//! (the whole job, with the free-run ablation, `metrics.json` and `report.md`).
//!
//! Building blocks: [`tensor`] (column-major f64 storage viewed by faer), [`layers`] (dense,
//! LSTM cell; forward/backward pairs), [`math`] (fast exp/tanh/σ), [`optim`] (Adam),
//! [`scaling`], [`config`] (TOML), [`cpu`] (on-CPU timing) and [`synthetic`] (a modal test
//! system). FOM datasets come from `fom_sim::dataset` ([`pipeline::build_fom`]).
//!
//! ```
//! use rom_train::synthetic::{dataset, SyntheticSpec};
//! use rom_train::train::{fit, Checkpoints, Progress};
//! use rom_train::Config;
//!
//! let spec = SyntheticSpec { nodes: 4, cases: 3, duration_s: 20.0, dt_s: 0.02 };
//! let ds = dataset(&spec, 1);
//! let mut cfg = Config::default();
//! cfg.autoencoder.epochs = 2;
//! cfg.lstm.epochs = 1;
//! cfg.lstm.hidden = 8;
//! cfg.lstm.window = 20;
//! let fitted = fit(&cfg, &ds.train, &Checkpoints::Off, Progress::Hide)?;
//! let x = fitted.rom.predict(&ds.test[0].loads); // free run from rest, metres
//! assert_eq!((x.rows(), x.cols()), (8, ds.test[0].steps()));
//! # Ok::<(), rom_train::Error>(())
//! ```

pub mod autoencoder;
pub mod baseline;
pub mod bound;
pub mod checkpoint;
pub mod config;
pub mod cpu;
pub mod data;
pub mod error;
pub mod eval;
pub mod export;
pub mod layers;
pub mod math;
pub mod metrics;
pub mod optim;
pub mod pipeline;
pub mod report;
pub mod rom;
pub mod scaling;
pub mod sequence;
pub mod state;
pub mod synthetic;
pub mod tensor;
pub mod train;

pub use autoencoder::{AeConfig, Autoencoder};
pub use config::{Config, EvalConfig};
pub use data::{Case, Dataset};
pub use error::Error;
pub use eval::{nmse, Nmse};
pub use rom::Rom;
pub use sequence::{LatentLstm, LstmConfig};
pub use train::{fit, Checkpoints, Fitted, Progress};
