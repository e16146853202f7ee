//! # ssi-rom-tests
//!
//! Support library of the cross-crate tests (the tests themselves are the one integration
//! binary `tests/it/main.rs`; see `README.md` for what they prove).
//!
//! - [`host`]: the second implementation every comparison is made against: a
//!   [`rom_train::Rom`] (f64) built from a [`rom_infer::ModelSpec`], and runners that drive the
//!   embedded engine ([`rom_infer::Model`], f32/int8) and the host model over the same forcing.
//! - [`fixed_ref`]: a second implementation of rom-infer's fixed-point arithmetic (FORMAT.md),
//!   integer for integer, for the bit-exact comparison.
//! - [`mod@reference`]: a plain f64 implementation of docs/rom-math.md with play operators and
//!   the latent skip, the reference of the skip's equivalence tests.
//! - [`check`]: the proptest configuration (fixed seed, case count from
//!   `SSI_ROM_PROPTEST_CASES`), the shared strategies, and the error metrics and tolerances with
//!   their derivations.

pub mod check;
pub mod fixed_ref;
pub mod host;
pub mod reference;
