//! rom-train: autoencoder + LSTM reduced-order model training (issue 5).
pub mod autoencoder;
pub mod checkpoint;
pub mod config;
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
pub mod synthetic;
pub mod tensor;
pub mod train;

pub use config::Config;
pub use error::Error;
pub use rom::Rom;
