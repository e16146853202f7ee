//! The evaluation stage: how well a model reproduces the FOM on a case.
//!
//! [`nmse`] (the study's metric) over the [`windows`] of `[eval]` (steady state, transient,
//! after the onset); [`score`] runs any [`predictor`] on a case and scores it, and evaluates
//! the trained ROM in full (free run, the autoencoder alone and the [`decoder_bound`]).

pub mod decoder_bound;
pub mod nmse;
pub mod predictor;
pub mod score;
pub mod windows;
