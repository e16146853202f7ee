//! # rom-infer
//!
//! `no_std`, allocation-free inference for the ssi-rom reduced-order model of a monopile in
//! nonlinear soil: an LSTM that advances a 4-variable latent state from the mudline loads, and
//! the autoencoder's decoder that turns the latent into the lateral displacements of all pile
//! nodes. The arithmetic is the contract in `docs/rom-math.md`; the file format is in
//! `FORMAT.md`.
//!
//! Pipeline position: rom-train fits the model and exports it with `encode` (feature `std`);
//! firmware embeds the file, loads it with [`Model::from_bytes`] and calls [`Model::step`] once
//! per sample period.
//!
//! - [`format`](mod@format): the file's wire types, [`Precision`], [`Dims`], [`crc32`], the checks
//!   of a single wire array.
//! - `tensor`: borrowed f32 / int8 views into the file and the matrix–vector kernels.
//! - `load`: the validating parser, bytes → checked views ([`Model::from_bytes`] and `decode`).
//! - `activation`: σ and tanh from one branch-free, bit-reproducible f32 exponential.
//! - `fixed`: the integer engine of the fixed-point precisions (Q15 activations, i16/i8
//!   weights, i32 accumulators, table σ/tanh) and its kernels.
//! - [`model`]: [`Model`] (immutable, borrows the file), [`State`] (mutable, 680 B for the study),
//!   `step`, and the study aliases [`StudyModel`] / [`StudyState`].
//! - [`error`]: the one [`Error`] type.
//! - `spec` (feature `std`): `ModelSpec`; its `writer` (`encode`), `reader` (`decode`) and
//!   `random` generator (`ModelSpec::random`, `random_forcing`).
//!
//! Imports run one way: `format` → `tensor`, `fixed` → `load` → `model`, and `spec` → `load`.
//!
//! ```
//! # #[cfg(feature = "std")] {
//! use rom_infer::{encode, Dims, ModelSpec, Precision, StudyModel};
//! // On a microcontroller:
//! // static MODEL: &rom_infer::Aligned<[u8]> = &rom_infer::Aligned(*include_bytes!("model.postcard"));
//! let file = encode(&ModelSpec::random(42, Dims::STUDY), Precision::Int8)?;
//! let model = StudyModel::from_bytes(&file)?;
//! let mut state = model.new_state();
//! for k in 0..100 {
//!     let t = k as f32 * model.dt_s();
//!     let forcing = [3.0e6 * libm::sinf(t), 0.0, 0.0, 8.0e7 * libm::sinf(t)]; // N, N, N·m, N·m
//!     let displacements_m = model.step(&mut state, &forcing);
//!     assert!(displacements_m.iter().all(|x| x.is_finite()));
//! }
//! # }
//! # Ok::<(), rom_infer::Error>(())
//! ```
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
// No data-dependent panic path in the library (tests may unwrap).
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::indexing_slicing,
        clippy::panic,
        clippy::unreachable,
        clippy::todo,
        clippy::unimplemented
    )
)]

#[cfg(target_endian = "big")]
compile_error!("rom-infer reads little-endian model files in place: little-endian targets only");

mod activation;
pub mod error;
mod fixed;
pub mod format;
mod load;
pub mod model;
#[cfg(any(test, feature = "std"))]
mod spec;
mod tensor;

pub use error::Error;
pub use format::Aligned;
pub use format::{
    crc32, Activation, Dims, Precision, FORMAT_VERSION, INERTIA_VERSION, MAGIC, MAX_SKIP_TERMS,
    MIX_VERSION, OLDEST_VERSION, SKIP_FACTORS, SKIP_NO_FACTOR,
};
pub use model::{
    EnvelopeStatus, Model, State, StudyModel, StudyPlayModel, StudyPlayState, StudyState,
};
#[cfg(any(test, feature = "std"))]
pub use spec::{
    decode, decode_fixed, decode_fixed_skip, encode, encode_with_forcing_range, random_forcing,
    study_dof_names, EnvelopeSpec, FixedSkip, FixedSpec, InertiaSpec, ModelSpec, PlaySpec,
    SkipSpec, DEFAULT_FORCING_RANGE,
};
