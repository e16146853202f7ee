//! # rom-infer-c
//!
//! The C API of [`rom_infer`]: the study's reduced-order model (4 mudline loads in, 62 pile
//! displacements out, one call per sample period) for firmware written in C. The crate is a
//! `staticlib` (`librom_infer_c.a`) plus the header `rom_infer.h`, which cbindgen generates
//! from this crate and which is committed next to `Cargo.toml`; a unit test regenerates it and
//! fails when the committed copy is stale.
//!
//! The design a C firmware engineer needs:
//!
//! - **No allocation, no globals.** The model file stays where it is (flash); the caller owns
//!   a [`RomModel`] (slices into the file) and a [`RomState`], typically as `static`
//!   variables, sized by [`ROM_MODEL_BYTES`] and [`ROM_STATE_BYTES`] (in C the smaller
//!   [`ROM_STATE_P8_BYTES`] with `ROM_INFER_STATE_P8`, for models of at most 8 play operators
//!   per channel).
//! - **Explicit state.** Nothing is reset behind the caller's back: [`ffi::rom_state_reset_sized`]
//!   puts a state at rest, [`ffi::rom_step`] advances it by one sample. One model can drive
//!   several states.
//! - **Every failure is a status code.** NULL or misaligned pointers, overlapping arguments,
//!   an uninitialised model, a state that was never reset, non-finite forcing and every
//!   [`rom_infer::Error`] of the model-file validation map to distinct [`RomStatus`] codes;
//!   [`ffi::rom_status_str`] names them. No input makes a function crash.
//!
//! Modules: [`status`] (the codes and their texts), [`ffi`] (the `extern "C"` functions, the
//! only place with `unsafe`).
//!
//! On bare-metal targets the crate is `no_std` and provides a panic handler (feature
//! `panic-handler`, default), which is never reached. On hosted targets it links `std` for the
//! panic runtime only: a `no_std` static library for a hosted target needs `panic = "abort"`
//! for the whole build, which the workspace's test profiles cannot use; the code itself uses
//! only `core`.
#![no_std]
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

#[cfg(any(test, not(target_os = "none")))]
extern crate std;

pub mod ffi;
pub mod status;

pub use status::{RomEnvelope, RomPrecision, RomStatus};

/// Forcing channels per step: fx, fy (N), mx, my (N·m) at the mudline, in this order.
pub const ROM_FORCING: usize = 4;
/// Latent variables of the autoencoder bottleneck (the LSTM's fed-back state).
pub const ROM_LATENT: usize = 4;
/// LSTM cells.
pub const ROM_HIDDEN: usize = 45;
/// Width of the decoder's tanh hidden layer.
pub const ROM_DEC_HIDDEN: usize = 62;
/// Outputs per step: lateral displacements in metres, x1..x31 then y1..y31 (node 1 at the
/// mudline, node 31 at the pile toe).
pub const ROM_OUTPUTS: usize = 62;
/// Largest number of play operators per forcing channel a model file may have here; the API
/// runs files with 0, 4, 8 or this many (rom-infer compiles one engine per count, about 33 KB
/// of Cortex-M4 code each, so the API carries only these four).
pub const ROM_MAX_PLAY: usize = 32;
/// Required alignment of the model file's first byte, in bytes (its f32 arrays are used in
/// place).
pub const ROM_FILE_ALIGN: usize = 4;

/// Bytes of a `rom_state_t` that holds the state of every model the API runs: the rom-infer
/// state of the largest play count (32 operators per channel: 1 192 bytes, the inertia
/// correction's forcing history of format v6 included) after a 4-byte reset marker and the
/// 4-byte play count: 1 200, a multiple of 16 (1 168 before format v6). The size of
/// `rom_state_t` unless `ROM_INFER_STATE_P8` is defined.
pub const ROM_STATE_FULL_BYTES: usize = 1200;
/// Bytes of a `rom_state_t` compiled with `ROM_INFER_STATE_P8` defined, for firmware that runs
/// models with at most 8 play operators per channel: the 808-byte state of 8 operators after
/// the same 8 bytes: 816 (784 before format v6). `rom_state_reset` refuses a model whose
/// state does not fit.
pub const ROM_STATE_P8_BYTES: usize = 816;
/// Bytes of a [`RomState`]: [`ROM_STATE_FULL_BYTES`]. In C, `ROM_STATE_BYTES` is defined by
/// `rom_infer.h` as `ROM_STATE_FULL_BYTES` or, with `ROM_INFER_STATE_P8`, `ROM_STATE_P8_BYTES`.
pub const ROM_STATE_BYTES: usize = ROM_STATE_FULL_BYTES;
/// Alignment of a `rom_state_t` (`RomState`), in bytes.
pub const ROM_STATE_ALIGN: usize = 4;

/// Bytes of a `rom_model_t` (`RomModel`) on a 32-bit target: the rom-infer model (slices into
/// the file, the play stage's and the envelope's included) with its play count and a 4-byte
/// initialisation marker, rounded up to 384 so that internal changes to rom-infer do not
/// change the C ABI.
#[cfg(target_pointer_width = "32")]
pub const ROM_MODEL_BYTES: usize = 384;
/// Bytes of a `rom_model_t` (`RomModel`) on a 64-bit target (the 32-bit layout with 8-byte
/// slices), with the same headroom.
#[cfg(target_pointer_width = "64")]
pub const ROM_MODEL_BYTES: usize = 768;
/// Alignment of a `rom_model_t` (`RomModel`), in bytes (that of a pointer).
#[cfg(target_pointer_width = "32")]
pub const ROM_MODEL_ALIGN: usize = 4;
/// Alignment of a `rom_model_t` (`RomModel`), in bytes (that of a pointer).
#[cfg(target_pointer_width = "64")]
pub const ROM_MODEL_ALIGN: usize = 8;

/// Storage for one loaded model, owned by the caller (a `static` or a stack variable).
///
/// Opaque: only `rom_model_init` writes it. After a successful init it holds slices into
/// the model file, so the file must stay in place and unchanged while the model is used. A
/// zero-filled `rom_model_t` (a C `static`) reads as "not initialised".
#[repr(C)]
pub union RomModel {
    /// Gives the type the alignment of a pointer.
    pub align: usize,
    /// The storage.
    pub bytes: [u8; ROM_MODEL_BYTES],
}

/// Storage for one ROM state (LSTM hidden and cell state, fed-back latent, play operators,
/// last output, the inertia correction's last two scaled forcings), owned by the caller.
///
/// Opaque: `rom_state_reset` initialises it, `rom_step` advances it. A
/// zero-filled `rom_state_t` reads as "not reset". It holds no pointer: it can be copied with
/// `memcpy` to save or restore the ROM's history. In C its size is `ROM_STATE_BYTES`, which
/// `ROM_INFER_STATE_P8` makes the smaller `ROM_STATE_P8_BYTES`; the library learns the size
/// at reset and never accesses the storage past it, so copy a state only into a storage of
/// the same size.
#[repr(C)]
pub union RomState {
    /// Gives the type 4-byte alignment.
    pub align: u32,
    /// The storage.
    pub bytes: [u8; ROM_STATE_BYTES],
}

// The C storage types hold the Rust ones: checked at compile time for every target built.
const _: () = {
    use core::mem::{align_of, size_of};
    assert!(size_of::<ffi::ModelSlot>() <= ROM_MODEL_BYTES);
    assert!(align_of::<ffi::ModelSlot>() <= ROM_MODEL_ALIGN);
    assert!(size_of::<RomModel>() == ROM_MODEL_BYTES);
    assert!(align_of::<RomModel>() == ROM_MODEL_ALIGN);
    assert!(ffi::STATE_AT + size_of::<ffi::States>() <= ROM_STATE_FULL_BYTES);
    assert!(align_of::<ffi::States>() <= ROM_STATE_ALIGN);
    assert!(ffi::STATE_AT % align_of::<ffi::States>() == 0);
    assert!(matches!(ffi::occupied(8), Some(n) if n <= ROM_STATE_P8_BYTES));
    assert!(ROM_STATE_P8_BYTES % ROM_STATE_ALIGN == 0);
    assert!(size_of::<RomState>() == ROM_STATE_BYTES);
    assert!(align_of::<RomState>() == ROM_STATE_ALIGN);
    assert!(ROM_FILE_ALIGN == align_of::<f32>());
};

/// Halts on a panic. Never reached: rom-infer and this crate deny every panicking construct
/// (`unwrap`, indexing, `panic!`), and `check.sh` checks that the C example firmware (init,
/// reset, step, latent, dt, precision, status texts) links no path to it at all. One path exists
/// in `rom_dof_name`: rom-infer's `dof_name` uses core's `str::split`, whose byte search keeps a
/// bounds check that core's own invariants make unreachable.
#[cfg(all(feature = "panic-handler", target_os = "none", not(test)))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    loop {
        core::hint::spin_loop();
    }
}

#[cfg(test)]
mod header;
