//! rom-train: autoencoder + LSTM reduced-order model training (issue 5).
pub mod autoencoder;
pub mod data;
pub mod error;
pub mod layers;
pub mod optim;
pub mod scaling;
pub mod sequence;
pub mod tensor;

pub use error::Error;
