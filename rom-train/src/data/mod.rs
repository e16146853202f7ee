//! The data stage: cases as tensors, datasets read and written in fom-sim's directory format,
//! where a run's data come from, and the scalings that turn physical loads and displacements
//! into the tensors the model trains on.
//!
//! [`case`] (one case, its checks, conversion from and to fom-sim's load and response types)
//! → [`dataset`] (training and held-out cases; directories through [`fom_sim::dataset`]) →
//! [`source`] (FOM build of a [`suite`], directory or [`synthetic`] system) → [`scaling`]; [`envelope`] is where in load space the training loads lie.

pub mod case;
pub mod dataset;
pub mod envelope;
pub mod sanity;
pub mod scaling;
pub mod source;
pub mod suite;
pub mod synthetic;
