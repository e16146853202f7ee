//! The model stage: the host model's architecture, forward and backward passes, in f64.
//!
//! Layers ([`dense`], [`lstm_cell`], their nonlinearities in [`activation`]) make up the
//! [`autoencoder`] (displacements ↔ latent) and the [`latent_lstm`] (scaled loads and the
//! previous latent → next latent); [`rom`] joins them with the scalings into the reduced-order
//! model and owns the host model file. Each model lists its trainable tensors once
//! ([`params`]). Nothing here trains: the loops, the optimiser and checkpoints are in
//! [`crate::train`].

pub mod activation;
pub mod autoencoder;
pub mod dense;
#[cfg(test)]
pub(crate) mod gradient_check;
pub mod inertia;
pub mod latent_lstm;
pub mod lstm_cell;
pub mod params;
pub mod play;
pub mod rom;
pub mod skip;
pub mod validate;
