//! The cross-crate tests of ssi-rom, one integration binary (see `tests/README.md`).
//!
//! - `equivalence`: rom-infer (f32, int8) against the rom-train host model (f64).
//! - `fixed`: rom-infer's fixed-point engine against a second integer implementation (bit for
//!   bit) and against its f32 engine (within a derived decoder bound).
//! - `format`: export round trips, corrupted files, arbitrary bytes.
//! - `skip`: the latent skip in rom-infer's f32 and int8 engines against an f64 reference.
//! - `inertia`: the inertia correction in the host model, the reference and rom-infer's f32
//!   and int8 engines.
//! - `end_to_end`: dataset → training → export → prediction by both engines; the ROM's
//!   leave-one-out through the CLI.

mod end_to_end;
mod equivalence;
mod fixed;
mod format;
mod inertia;
mod skip;
