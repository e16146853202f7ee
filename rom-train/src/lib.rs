//! # rom-train
//!
//! Trains the ssi-rom reduced-order model of a monopile in nonlinear soil on the host, in
//! f64, measures its fidelity the way the study does, and exports what `rom-infer` runs on
//! the turbine's microcontroller. The arithmetic of the model is the contract in
//! `docs/rom-math.md`.
//!
//! The crate is laid out by pipeline stage, one folder each:
//!
//! | stage | holds |
//! |---|---|
//! | [`data`] | cases as tensors, dataset directories (through [`fom_sim::dataset`]), data sources, the FOM suites, scalings, the synthetic test system |
//! | [`model`] | layers, [`Autoencoder`], [`LatentLstm`], the host model [`Rom`]: architecture, forward and backward only |
//! | [`train`] | the training loops, Adam, schedules, training state, checkpoints, progress, the ablation variants, the LSTM's latent targets and the latent search through the decoder |
//! | [`evaluate`] | NMSE, the evaluation windows, the decoder bound, scoring any [`Predictor`] |
//! | [`baseline`] | what the ROM must beat: the static cubic map of the loads and ARX, fitted on the same cases; leave-one-out |
//! | [`export`] | rom-infer's model file, and rom-infer's engine as a predictor |
//! | [`report`] | the `metrics.json` schema, Markdown, tables and figures |
//! | [`pipeline`] | the main job wiring the stages together |
//! | [`loo`] | leave-one-out over the presets: the whole ROM retrained per fold, beside the baselines |
//!
//! Shared by all: [`config`] (every TOML section), [`tensor`] (column-major f64 storage
//! viewed by faer), [`error`], [`io`] (atomic writes), [`timing`] (wall and on-CPU time).
//! Imports only run from a stage to the stages before it and to these shared modules.
//!
//! ```
//! use rom_train::data::synthetic::{dataset, SyntheticSpec};
//! use rom_train::train::fit::{fit, Checkpoints};
//! use rom_train::{Config, Progress};
//!
//! let spec = SyntheticSpec { nodes: 4, cases: 3, duration_s: 20.0, dt_s: 0.02 };
//! let ds = dataset(&spec, 1);
//! let mut cfg = Config::default();
//! cfg.autoencoder.epochs = 2;
//! cfg.lstm.epochs = 1;
//! cfg.lstm.hidden = 8;
//! cfg.lstm.window = 20;
//! let fitted = fit(&cfg, &ds.train, None, &Checkpoints::Off, Progress::Hide)?;
//! let x = fitted.rom.predict(&ds.test[0].loads); // free run from rest, metres
//! assert_eq!((x.rows(), x.cols()), (8, ds.test[0].steps()));
//! # Ok::<(), rom_train::Error>(())
//! ```

pub mod baseline;
pub mod config;
pub mod data;
pub mod error;
pub mod evaluate;
pub mod export;
pub mod io;
pub mod loo;
pub mod model;
pub mod pipeline;
pub mod report;
pub mod tensor;
pub mod timing;
pub mod train;

pub use config::{AeConfig, Config, EvalConfig, LstmConfig};
pub use data::case::Case;
pub use data::dataset::Dataset;
pub use data::scaling::Scaling;
pub use error::Error;
pub use evaluate::nmse::{nmse, Nmse};
pub use evaluate::predictor::Predictor;
pub use model::autoencoder::Autoencoder;
pub use model::dense::{Activation, Dense};
pub use model::latent_lstm::LatentLstm;
pub use model::lstm_cell::Lstm;
pub use model::rom::Rom;
pub use tensor::Tensor;
pub use train::fit::{fit, Checkpoints, Fitted};
pub use train::progress::Progress;
