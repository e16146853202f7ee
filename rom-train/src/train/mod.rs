//! The training stage: everything that changes weights.
//!
//! [`fit`](mod@fit) runs the whole job (normalisation → [`autoencoder`] loop → encoded latents →
//! the LSTM's [`latent_targets`] (optionally refined through the decoder by
//! [`latent_search`]) → [`skip`] fit → [`latent_lstm`] loop → the assembled [`Rom`](crate::model::rom::Rom)); the loops use
//! [`adam`], the [`schedule`]s, a [`state`] that both stages [`checkpoint`] after every
//! epoch, and [`progress`] bars. [`ablation`] lists the LSTM variants the pipeline trains on
//! the same autoencoder.

pub mod ablation;
pub mod adam;
pub mod autoencoder;
pub mod checkpoint;
pub mod fit;
pub mod latent_lstm;
pub mod latent_search;
pub mod latent_targets;
pub mod progress;
pub mod schedule;
pub mod skip;
pub mod state;
