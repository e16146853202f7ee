//! The `extern "C"` functions: the only place in the workspace with `unsafe`, all of it at
//! this boundary (raw pointers from C become references once they are checked).
//!
//! Every function checks its pointers before use: NULL, alignment for the pointee's type, and
//! overlap between arguments that Rust would otherwise see as aliasing references. A model or
//! state is recognised by a marker word written on success, so zero-filled storage (a C
//! `static`) reads as "not initialised" / "not reset" instead of being used. What cannot be
//! checked is left to the caller and stated on each function: that pointers point to memory of
//! the documented size, and that the model file outlives the model and stays unchanged.
#![allow(unsafe_code)]

use core::ffi::c_char;
use core::mem::{align_of, size_of};
use core::ptr;

use core::mem::ManuallyDrop;

use rom_infer::{EnvelopeStatus, StudyPlayModel, StudyPlayState};

use crate::status::{text_of_code, RomEnvelope, RomPrecision, RomStatus};
use crate::{RomModel, RomState, ROM_FILE_ALIGN, ROM_FORCING, ROM_LATENT, ROM_OUTPUTS};

/// Marker of an initialised [`ModelSlot`] ("ROMm").
const MODEL_MARK: u32 = 0x526f_4d6d;
/// Marker of a reset state storage ([`RomState`], "ROMs").
const STATE_MARK: u32 = 0x526f_4d73;

/// A loaded model of one of the play counts the API runs.
#[derive(Clone, Copy)]
pub(crate) enum AnyModel {
    P0(StudyPlayModel<'static, 0>),
    P4(StudyPlayModel<'static, 4>),
    P8(StudyPlayModel<'static, 8>),
    P32(StudyPlayModel<'static, 32>),
}

/// `$body` with `$m` bound to the model, whatever its play count.
macro_rules! with_model {
    ($model:expr, $m:ident => $body:expr) => {
        match $model {
            AnyModel::P0($m) => $body,
            AnyModel::P4($m) => $body,
            AnyModel::P8($m) => $body,
            AnyModel::P32($m) => $body,
        }
    };
}

impl AnyModel {
    /// Loads `bytes` with the engine of its play count.
    fn load(bytes: &'static [u8]) -> Result<AnyModel, rom_infer::Error> {
        match StudyPlayModel::<0>::from_bytes(bytes) {
            Err(rom_infer::Error::DimensionMismatch {
                field: "play",
                found: 4,
                ..
            }) => StudyPlayModel::<4>::from_bytes(bytes).map(AnyModel::P4),
            Err(rom_infer::Error::DimensionMismatch {
                field: "play",
                found: 8,
                ..
            }) => StudyPlayModel::<8>::from_bytes(bytes).map(AnyModel::P8),
            Err(rom_infer::Error::DimensionMismatch {
                field: "play",
                found: 32,
                ..
            }) => StudyPlayModel::<32>::from_bytes(bytes).map(AnyModel::P32),
            other => other.map(AnyModel::P0),
        }
    }

    fn play_count(&self) -> u32 {
        match self {
            AnyModel::P0(_) => 0,
            AnyModel::P4(_) => 4,
            AnyModel::P8(_) => 8,
            AnyModel::P32(_) => 32,
        }
    }
}

/// What a [`RomModel`] holds after a successful `rom_model_init`.
#[repr(C)]
pub(crate) struct ModelSlot {
    mark: u32,
    model: AnyModel,
}

/// Byte offset of the reset marker (a `u32`) in a state storage ([`RomState`]).
const MARK_AT: usize = 0;
/// Byte offset of the play count (a `u32`): which member of [`States`] follows.
const PLAY_AT: usize = 4;
/// Byte offset of the state, the member of [`States`] that the play count names.
pub(crate) const STATE_AT: usize = 8;

/// The state of each play count the API runs. Only the member of the storage's play count is
/// ever written or read, and the caller's storage holds at least that member (checked by
/// `rom_state_reset_sized`), which may be less than this union (a `rom_state_t` of
/// `ROM_STATE_P8_BYTES`): so a storage is reached through the byte offsets above and never as
/// a whole. Every state type is free of padding and reset zeroes the whole storage first, so
/// all of the caller's bytes are initialised (C may `memcpy` and `memcmp` them).
#[repr(C)]
pub(crate) union States {
    p0: ManuallyDrop<StudyPlayState<0>>,
    p4: ManuallyDrop<StudyPlayState<4>>,
    p8: ManuallyDrop<StudyPlayState<8>>,
    p32: ManuallyDrop<StudyPlayState<32>>,
}

/// Bytes of a storage that a state of `play` operators per channel occupies (marker, play
/// count and state), `None` for a count the API does not run.
pub(crate) const fn occupied(play: u32) -> Option<usize> {
    match play {
        0 => Some(STATE_AT + size_of::<StudyPlayState<0>>()),
        4 => Some(STATE_AT + size_of::<StudyPlayState<4>>()),
        8 => Some(STATE_AT + size_of::<StudyPlayState<8>>()),
        32 => Some(STATE_AT + size_of::<StudyPlayState<32>>()),
        _ => None,
    }
}

/// The reset marker and the play count of the storage at `state`.
///
/// # Safety
/// `state` is non-NULL, aligned, and points to at least `STATE_AT` readable bytes (every
/// state storage has them).
unsafe fn header(state: *const RomState) -> (u32, u32) {
    let base = state.cast::<u8>();
    // SAFETY: both words lie in the first STATE_AT bytes (caller), 4-byte aligned like the
    // storage; any bit pattern is a valid u32.
    unsafe {
        (
            base.add(MARK_AT).cast::<u32>().read(),
            base.add(PLAY_AT).cast::<u32>().read(),
        )
    }
}

/// The bytes of the storage at `state` that the calls on a state read or write: marker, play
/// count and state of a reset storage; only the first `STATE_AT` of any other (all that is
/// read before the call returns `STATE_NOT_RESET`).
///
/// # Safety
/// As [`header`].
unsafe fn footprint(state: *const RomState) -> usize {
    // SAFETY: the caller's guarantees.
    match unsafe { header(state) } {
        (STATE_MARK, play) => occupied(play).unwrap_or(STATE_AT),
        _ => STATE_AT,
    }
}

/// The `P`-operator state in the storage at `state`.
///
/// # Safety
/// `state` is aligned, points to a reset storage whose play count is `P` (so it holds
/// `occupied(P)` bytes), and no other reference to it exists for `'s`.
unsafe fn state_mut<'s, const P: usize>(state: *mut RomState) -> &'s mut StudyPlayState<P> {
    // SAFETY: the caller's guarantees; STATE_AT is a multiple of the state's alignment (checked
    // at compile time in lib.rs).
    unsafe { &mut *state.cast::<u8>().add(STATE_AT).cast::<StudyPlayState<P>>() }
}

/// The latent and the envelope status of the reset state at `state`, `None` for an unknown
/// play count (storage not written by `rom_state_reset`).
///
/// # Safety
/// `state` is aligned and points to a storage whose marker says it is reset.
unsafe fn state_view(state: *const RomState) -> Option<([f32; ROM_LATENT], EnvelopeStatus)> {
    // SAFETY: a reset storage has its header (caller).
    let (_, play) = unsafe { header(state) };
    // SAFETY: inside the storage (STATE_AT < occupied(play) for every count); only the
    // address is computed.
    let base = unsafe { state.cast::<u8>().add(STATE_AT) };
    // SAFETY: `play` names the member `rom_state_reset` wrote, which the storage holds.
    unsafe {
        match play {
            0 => {
                let s = &*base.cast::<StudyPlayState<0>>();
                Some((*s.latent(), s.envelope()))
            }
            4 => {
                let s = &*base.cast::<StudyPlayState<4>>();
                Some((*s.latent(), s.envelope()))
            }
            8 => {
                let s = &*base.cast::<StudyPlayState<8>>();
                Some((*s.latent(), s.envelope()))
            }
            32 => {
                let s = &*base.cast::<StudyPlayState<32>>();
                Some((*s.latent(), s.envelope()))
            }
            _ => None,
        }
    }
}

/// `p` is aligned for `T`: `align_of::<T>()` divides its address.
fn aligned<T>(p: *const T) -> bool {
    (p as usize) % align_of::<T>() == 0
}

/// The half-open address ranges `[a, a + a_len)` and `[b, b + b_len)` share a byte.
fn overlap(a: *const u8, a_len: usize, b: *const u8, b_len: usize) -> bool {
    let (a, b) = (a as usize, b as usize);
    a < b.saturating_add(b_len) && b < a.saturating_add(a_len)
}

/// The model in `model`, or why there is none.
///
/// # Safety
/// `model`, if non-NULL and aligned, points to `ROM_MODEL_BYTES` readable bytes.
unsafe fn model_ref<'m>(model: *const RomModel) -> Result<&'m AnyModel, RomStatus> {
    if model.is_null() {
        return Err(RomStatus::NullArgument);
    }
    let slot = model.cast::<ModelSlot>();
    if !aligned(slot) {
        return Err(RomStatus::MisalignedArgument);
    }
    // SAFETY: non-NULL, aligned for ModelSlot (checked above), and the caller guarantees
    // ROM_MODEL_BYTES >= size_of::<ModelSlot>() readable bytes; the marker is a plain u32, valid
    // for any bit pattern.
    let mark = unsafe { ptr::addr_of!((*slot).mark).read() };
    if mark != MODEL_MARK {
        return Err(RomStatus::NotInitialised);
    }
    // SAFETY: the marker is written only by `rom_model_init`, after a complete, valid ModelSlot
    // (whose file the caller keeps alive and unchanged); nothing in this API mutates it
    // afterwards, so a shared reference is sound.
    Ok(unsafe { &(*slot).model })
}

/// Loads a model from a model file (format of rom-infer's FORMAT.md) into `model`.
///
/// The file is validated as rom-infer's `Model::from_bytes` does: magic, format version,
/// CRC-32, 4-byte alignment of the file and of every array, the dimensions against the study's
/// (`ROM_FORCING`, `ROM_LATENT`, `ROM_HIDDEN`, `ROM_DEC_HIDDEN`, `ROM_OUTPUTS`), activations,
/// DOF names, every array length, finite values, positive scales, `z_init` in [-1, 1]. The
/// weights are not copied: `model` refers to `file` in place.
///
/// Returns `ROM_STATUS_OK`, or an argument status (`NULL_ARGUMENT`, `MISALIGNED_ARGUMENT` for
/// `model`, `FILE_MISALIGNED`, `FILE_TOO_LARGE`, `OVERLAP` when `model` lies inside the file)
/// or a `ROM_STATUS_FILE_*` code naming the first check that failed. On any failure `model`
/// (when it is a valid pointer) is marked "not initialised".
///
/// # Safety
/// `file` points to `len` readable bytes that stay in place and unchanged for as long as
/// `model` is used (flash, or a buffer that outlives the model); `model` points to writable
/// storage of `ROM_MODEL_BYTES` bytes.
#[no_mangle]
pub unsafe extern "C" fn rom_model_init(
    file: *const u8,
    len: usize,
    model: *mut RomModel,
) -> RomStatus {
    if model.is_null() {
        return RomStatus::NullArgument;
    }
    let slot = model.cast::<ModelSlot>();
    if !aligned(slot) {
        return RomStatus::MisalignedArgument;
    }
    // Invalidate first: a failed init must not leave an older model usable.
    // SAFETY: `slot` is non-NULL and aligned (checked above) and the caller guarantees
    // ROM_MODEL_BYTES writable bytes; writing the u32 marker creates no reference.
    unsafe { ptr::addr_of_mut!((*slot).mark).write(0) };
    if file.is_null() {
        return RomStatus::NullArgument;
    }
    if len > isize::MAX as usize || (file as usize).checked_add(len).is_none() {
        return RomStatus::FileTooLarge;
    }
    if (file as usize) % ROM_FILE_ALIGN != 0 {
        return RomStatus::FileMisaligned;
    }
    if overlap(file, len, model.cast::<u8>(), size_of::<RomModel>()) {
        return RomStatus::Overlap;
    }
    // SAFETY: non-NULL, `len` readable bytes (caller), len <= isize::MAX and no wrap (checked),
    // and, as the caller guarantees, not mutated while the model lives, which is what the
    // 'static lifetime stands for here.
    let bytes: &'static [u8] = unsafe { core::slice::from_raw_parts(file, len) };
    match AnyModel::load(bytes) {
        Ok(m) => {
            // SAFETY: `slot` is aligned and points to ROM_MODEL_BYTES >= size_of::<ModelSlot>()
            // writable bytes that do not overlap the file (checked); `write` does not read or
            // drop the old contents.
            unsafe {
                slot.write(ModelSlot {
                    mark: MODEL_MARK,
                    model: m,
                })
            };
            RomStatus::Ok
        }
        Err(e) => RomStatus::from_error(&e),
    }
}

/// Puts the state storage `state` of `state_bytes` bytes at rest for `model`: LSTM hidden and
/// cell state zero, latent at the model's `z_init`, output zeros, the inertia correction's
/// forcing history empty (format v6: the next step starts it from its own forcing). Call it before the first
/// `rom_step` and whenever the history should be forgotten (after a sensor outage, say).
///
/// C calls it as `rom_state_reset(&model, &state)`, a macro of `rom_infer.h` that passes
/// `sizeof(rom_state_t)`, the size the calling code was compiled with (`ROM_STATE_BYTES`:
/// `ROM_STATE_FULL_BYTES`, or `ROM_STATE_P8_BYTES` with `ROM_INFER_STATE_P8` defined), so a
/// storage too small for the model's state is refused instead of overrun. All `state_bytes`
/// bytes are zeroed first (at most `ROM_STATE_FULL_BYTES`, all a state can use).
///
/// Returns `ROM_STATUS_OK`, `NULL_ARGUMENT`, `MISALIGNED_ARGUMENT`, `NOT_INITIALISED` (model),
/// `OVERLAP` (state inside the model storage) or `STATE_TOO_SMALL` (`state_bytes` below the
/// model's state: a model with more than 8 play operators per channel in a
/// `ROM_STATE_P8_BYTES` storage). On failure the storage is not written.
///
/// # Safety
/// `model` points to `ROM_MODEL_BYTES` readable bytes, `state` to `state_bytes` writable
/// bytes.
#[no_mangle]
pub unsafe extern "C" fn rom_state_reset_sized(
    model: *const RomModel,
    state: *mut RomState,
    state_bytes: usize,
) -> RomStatus {
    if state.is_null() {
        return RomStatus::NullArgument;
    }
    if !aligned(state) {
        return RomStatus::MisalignedArgument;
    }
    let len = state_bytes.min(size_of::<RomState>());
    if overlap(
        state.cast::<u8>(),
        len,
        model.cast::<u8>(),
        size_of::<RomModel>(),
    ) {
        return RomStatus::Overlap;
    }
    // SAFETY: model_ref checks NULL, alignment and the marker; the caller guarantees the size.
    let m = match unsafe { model_ref(model) } {
        Ok(m) => m,
        Err(s) => return s,
    };
    let play = m.play_count();
    match occupied(play) {
        Some(needed) if needed <= len => {}
        _ => return RomStatus::StateTooSmall,
    }
    // SAFETY: `state` is non-NULL and aligned (checked) and points to `len` <= `state_bytes`
    // writable bytes (caller), at least the `occupied(play)` bytes the header and the state
    // take (checked), none of them in the model storage (checked); the state starts at
    // STATE_AT, a multiple of its alignment; `write` neither reads nor drops the old,
    // possibly uninitialised, contents.
    unsafe {
        let base = state.cast::<u8>();
        ptr::write_bytes(base, 0, len);
        base.add(PLAY_AT).cast::<u32>().write(play);
        let at = base.add(STATE_AT);
        match m {
            AnyModel::P0(m) => at.cast::<StudyPlayState<0>>().write(m.new_state()),
            AnyModel::P4(m) => at.cast::<StudyPlayState<4>>().write(m.new_state()),
            AnyModel::P8(m) => at.cast::<StudyPlayState<8>>().write(m.new_state()),
            AnyModel::P32(m) => at.cast::<StudyPlayState<32>>().write(m.new_state()),
        }
        base.add(MARK_AT).cast::<u32>().write(STATE_MARK);
    };
    RomStatus::Ok
}

/// Advances `state` by one sample: `forcing` (`ROM_FORCING` floats: fx, fy in N, mx, my in
/// N·m) in, `out` (`ROM_OUTPUTS` floats: displacements in m, x1..x31 then y1..y31) out.
///
/// Bit for bit the computation of rom-infer's `Model::step`. Call it once per
/// `rom_model_dt_s` seconds. Returns `ROM_STATUS_OK`, `NULL_ARGUMENT`, `MISALIGNED_ARGUMENT`
/// (storage or a float array), `OVERLAP` (state or `out` overlapping the model storage, `out`
/// overlapping the state), `NOT_INITIALISED`, `STATE_NOT_RESET`, or `NON_FINITE_FORCING`
/// (a NaN or infinite load: the state and `out` are left unchanged, so one bad sample does
/// not poison the history). On any failure `out` is not written.
///
/// # Safety
/// `model` points to `ROM_MODEL_BYTES` readable bytes, `state` to a state storage (the
/// `rom_state_t` that `rom_state_reset` was given), `forcing` to `ROM_FORCING` readable floats
/// and `out` to `ROM_OUTPUTS` writable floats.
#[no_mangle]
pub unsafe extern "C" fn rom_step(
    model: *const RomModel,
    state: *mut RomState,
    forcing: *const f32,
    out: *mut f32,
) -> RomStatus {
    if state.is_null() || forcing.is_null() || out.is_null() {
        return RomStatus::NullArgument;
    }
    if !aligned(state) || !aligned(forcing) || !aligned(out) {
        return RomStatus::MisalignedArgument;
    }
    // SAFETY: non-NULL and aligned (checked), a state storage (caller).
    let (mark, play) = unsafe { header(state) };
    // SAFETY: as just said.
    let state_len = unsafe { footprint(state) };
    let model_bytes = (model.cast::<u8>(), size_of::<RomModel>());
    let state_bytes = (state.cast::<u8>().cast_const(), state_len);
    let out_bytes = (
        out.cast::<u8>().cast_const(),
        ROM_OUTPUTS * size_of::<f32>(),
    );
    if overlap(state_bytes.0, state_bytes.1, model_bytes.0, model_bytes.1)
        || overlap(out_bytes.0, out_bytes.1, model_bytes.0, model_bytes.1)
        || overlap(out_bytes.0, out_bytes.1, state_bytes.0, state_bytes.1)
    {
        return RomStatus::Overlap;
    }
    // SAFETY: model_ref checks NULL, alignment and the marker; the caller guarantees the size.
    let m = match unsafe { model_ref(model) } {
        Ok(m) => m,
        Err(s) => return s,
    };
    // Copied before the state is borrowed mutably, so `forcing` may point anywhere, even into
    // the state.
    // SAFETY: non-NULL and aligned (checked), ROM_FORCING readable floats (caller); any bit
    // pattern is a valid f32.
    let u: [f32; ROM_FORCING] = unsafe { forcing.cast::<[f32; ROM_FORCING]>().read() };
    if !u.iter().all(|v| v.is_finite()) {
        return RomStatus::NonFiniteForcing;
    }
    if mark != STATE_MARK {
        return RomStatus::StateNotReset;
    }
    let x = match (m, play) {
        // The marker is written only by `rom_state_reset_sized`, after a complete state of the
        // play count it stored, in a storage it checked to hold it (every bit pattern of the
        // state's f32 arrays is valid anyway); `play` equals the model's count, so it names
        // that state; the state's bytes overlap neither the model nor `out` (checked): this is
        // the only reference to them.
        (AnyModel::P0(m), 0) => {
            // SAFETY: as just said.
            m.step(unsafe { state_mut::<0>(state) }, &u)
        }
        // SAFETY: as above.
        (AnyModel::P4(m), 4) => m.step(unsafe { state_mut::<4>(state) }, &u),
        // SAFETY: as above.
        (AnyModel::P8(m), 8) => m.step(unsafe { state_mut::<8>(state) }, &u),
        // SAFETY: as above.
        (AnyModel::P32(m), 32) => m.step(unsafe { state_mut::<32>(state) }, &u),
        _ => return RomStatus::StateModelMismatch,
    };
    // SAFETY: `out` is non-NULL, aligned, ROM_OUTPUTS writable floats (caller), and overlaps
    // neither the state `x` lives in nor the model (checked).
    unsafe { out.cast::<[f32; ROM_OUTPUTS]>().write(*x) };
    RomStatus::Ok
}

/// Copies the latent of the last step (bottleneck units, in [-1, 1]; after a reset the
/// model's `z_init`) into `latent` (`ROM_LATENT` floats): the ROM's 4-number summary of the
/// pile's deformed shape, useful for logging and for the bit-for-bit checks.
///
/// Returns `ROM_STATUS_OK`, `NULL_ARGUMENT`, `MISALIGNED_ARGUMENT`, `STATE_NOT_RESET` or
/// `OVERLAP` (`latent` inside the state).
///
/// # Safety
/// `state` points to a state storage (the `rom_state_t` that `rom_state_reset` was given),
/// `latent` to `ROM_LATENT` writable floats.
#[no_mangle]
pub unsafe extern "C" fn rom_state_latent(state: *const RomState, latent: *mut f32) -> RomStatus {
    if state.is_null() || latent.is_null() {
        return RomStatus::NullArgument;
    }
    if !aligned(state) || !aligned(latent) {
        return RomStatus::MisalignedArgument;
    }
    // SAFETY: non-NULL and aligned (checked), a state storage (caller).
    let (mark, _) = unsafe { header(state) };
    // SAFETY: as just said.
    let state_len = unsafe { footprint(state) };
    if overlap(
        latent.cast::<u8>().cast_const(),
        ROM_LATENT * size_of::<f32>(),
        state.cast::<u8>(),
        state_len,
    ) {
        return RomStatus::Overlap;
    }
    if mark != STATE_MARK {
        return RomStatus::StateNotReset;
    }
    // SAFETY: a reset state (marker) is fully written; the copy ends the shared borrow
    // before `latent` is written.
    let Some((z, _)) = (unsafe { state_view(state) }) else {
        return RomStatus::StateNotReset;
    };
    // SAFETY: non-NULL, aligned, ROM_LATENT writable floats (caller), outside the state
    // (checked).
    unsafe { latent.cast::<[f32; ROM_LATENT]>().write(z) };
    RomStatus::Ok
}

/// Sample period the model was trained for, in seconds (> 0): call `rom_step` at this rate.
/// Returns 0 when `model` is NULL, misaligned or not initialised.
///
/// # Safety
/// `model`, if non-NULL, points to `ROM_MODEL_BYTES` readable bytes.
#[no_mangle]
pub unsafe extern "C" fn rom_model_dt_s(model: *const RomModel) -> f32 {
    // SAFETY: model_ref checks NULL, alignment and the marker; the caller guarantees the size.
    match unsafe { model_ref(model) } {
        Ok(m) => with_model!(m, m => m.dt_s()),
        Err(_) => 0.0,
    }
}

/// Weight precision of the model (`ROM_PRECISION_F32` or `ROM_PRECISION_INT8`;
/// `ROM_PRECISION_NONE` when `model` is NULL, misaligned or not initialised).
///
/// # Safety
/// `model`, if non-NULL, points to `ROM_MODEL_BYTES` readable bytes.
#[no_mangle]
pub unsafe extern "C" fn rom_model_precision(model: *const RomModel) -> RomPrecision {
    // SAFETY: model_ref checks NULL, alignment and the marker; the caller guarantees the size.
    match unsafe { model_ref(model) } {
        Ok(m) => RomPrecision::from_precision(with_model!(m, m => m.precision())),
        Err(_) => RomPrecision::None,
    }
}

/// Writes the name of output `index` (`x1`..`x31`, `y1`..`y31` for the study; index 0 is the
/// first element of `rom_step`'s `out`) into `buf` as a NUL-terminated string.
///
/// Returns `ROM_STATUS_OK`, `NULL_ARGUMENT`, `MISALIGNED_ARGUMENT`, `NOT_INITIALISED`,
/// `INDEX_OUT_OF_RANGE` (`index >= ROM_OUTPUTS`), `OVERLAP` (`buf` inside the model storage
/// or over the name in the file) or `BUFFER_TOO_SHORT` (`buf_len` < name length + 1). On failure `buf` holds an empty string
/// when `buf_len > 0`.
///
/// # Safety
/// `model` points to `ROM_MODEL_BYTES` readable bytes, `buf` to `buf_len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn rom_dof_name(
    model: *const RomModel,
    index: usize,
    buf: *mut c_char,
    buf_len: usize,
) -> RomStatus {
    if buf.is_null() {
        return RomStatus::NullArgument;
    }
    // Only the bytes actually written are ever touched (at most the name and its NUL), so a
    // generous `buf_len` is harmless.
    let buf = buf.cast::<u8>();
    let model_bytes = (model.cast::<u8>(), size_of::<RomModel>());
    let in_model = |n: usize| overlap(buf.cast_const(), n, model_bytes.0, model_bytes.1);
    if in_model(buf_len.min(1)) {
        return RomStatus::Overlap;
    }
    if buf_len > 0 {
        // SAFETY: non-NULL with at least one writable byte (caller), outside the model storage
        // (checked); u8 has no alignment.
        unsafe { buf.write(0) };
    }
    // SAFETY: model_ref checks NULL, alignment and the marker; the caller guarantees the size.
    let m = match unsafe { model_ref(model) } {
        Ok(m) => m,
        Err(s) => return s,
    };
    let name = match with_model!(m, m => m.dof_name(index)) {
        Some(n) => n.as_bytes(),
        None => return RomStatus::IndexOutOfRange,
    };
    let needed = name.len() + 1;
    if buf_len < needed {
        return RomStatus::BufferTooShort;
    }
    if in_model(needed) || overlap(buf.cast_const(), needed, name.as_ptr(), name.len()) {
        return RomStatus::Overlap;
    }
    // SAFETY: `needed` <= `buf_len` writable bytes (caller), outside the model storage and the
    // name's bytes in the file (both checked); u8 has no alignment.
    let dst: &mut [u8] = unsafe { core::slice::from_raw_parts_mut(buf, needed) };
    if let Some((text, nul)) = dst.split_at_mut_checked(name.len()) {
        text.copy_from_slice(name);
        nul.fill(0);
    }
    RomStatus::Ok
}

/// Number of play operators per forcing channel of the model (0, 4, 8 or 32; 0 is the study's
/// LSTM on the scaled loads alone), or -1 when `model` is NULL, misaligned or not initialised.
///
/// # Safety
/// `model`, if non-NULL, points to `ROM_MODEL_BYTES` readable bytes.
#[no_mangle]
pub unsafe extern "C" fn rom_model_play_count(model: *const RomModel) -> i32 {
    // SAFETY: model_ref checks NULL, alignment and the marker; the caller guarantees the size.
    match unsafe { model_ref(model) } {
        Ok(m) => with_model!(m, m => m.play_count()) as i32,
        Err(_) => -1,
    }
}

/// Writes into `envelope` where the last step's forcing lay relative to the model's training
/// envelope (`ROM_ENVELOPE_NONE` for a model file without one; `ROM_ENVELOPE_INSIDE` after a
/// reset): when it is outside, the ROM extrapolates and its output deserves a flag.
///
/// Returns `ROM_STATUS_OK`, `NULL_ARGUMENT`, `MISALIGNED_ARGUMENT`, `STATE_NOT_RESET` or
/// `OVERLAP` (`envelope` inside the state).
///
/// # Safety
/// `state` points to a state storage (the `rom_state_t` that `rom_state_reset` was given),
/// `envelope` to one writable
/// `rom_envelope_t`.
#[no_mangle]
pub unsafe extern "C" fn rom_state_envelope(
    state: *const RomState,
    envelope: *mut RomEnvelope,
) -> RomStatus {
    if state.is_null() || envelope.is_null() {
        return RomStatus::NullArgument;
    }
    if !aligned(state) || !aligned(envelope) {
        return RomStatus::MisalignedArgument;
    }
    // SAFETY: non-NULL and aligned (checked), a state storage (caller).
    let (mark, _) = unsafe { header(state) };
    // SAFETY: as just said.
    let state_len = unsafe { footprint(state) };
    if overlap(
        envelope.cast::<u8>().cast_const(),
        size_of::<RomEnvelope>(),
        state.cast::<u8>(),
        state_len,
    ) {
        return RomStatus::Overlap;
    }
    if mark != STATE_MARK {
        return RomStatus::StateNotReset;
    }
    // SAFETY: a reset state (marker) is fully written; the copy ends the shared borrow.
    let Some((_, status)) = (unsafe { state_view(state) }) else {
        return RomStatus::StateNotReset;
    };
    let e = RomEnvelope::from_status(status);
    // SAFETY: non-NULL, aligned, writable (caller), outside the state (checked).
    unsafe { envelope.write(e) };
    RomStatus::Ok
}

/// A constant, NUL-terminated, one-line description of `status` (any `rom_status_t` value; a
/// value that is not a status gives "unknown status code"). Never NULL.
#[no_mangle]
pub extern "C" fn rom_status_str(status: i32) -> *const c_char {
    text_of_code(status)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rom_infer::{
        encode, random_forcing, Dims, EnvelopeStatus, ModelSpec, Precision, StudyModel,
    };
    use std::vec;
    use std::vec::Vec;

    /// A model file in 4-byte-aligned storage, as firmware would place it.
    struct File {
        words: Vec<u32>,
        len: usize,
    }

    impl File {
        fn new(bytes: &[u8]) -> File {
            let mut words = vec![0u32; bytes.len().div_ceil(4)];
            for (w, chunk) in words.iter_mut().zip(bytes.chunks(4)) {
                let mut b = [0u8; 4];
                b[..chunk.len()].copy_from_slice(chunk);
                *w = u32::from_le_bytes(b);
            }
            File {
                words,
                len: bytes.len(),
            }
        }

        fn ptr(&self) -> *const u8 {
            self.words.as_ptr().cast()
        }
    }

    const ZERO_MODEL: RomModel = RomModel {
        bytes: [0; crate::ROM_MODEL_BYTES],
    };
    const ZERO_STATE: RomState = RomState {
        bytes: [0; crate::ROM_STATE_BYTES],
    };

    /// What C's `rom_state_reset(&model, &state)` expands to for a `rom_state_t` of
    /// `ROM_STATE_FULL_BYTES`.
    ///
    /// # Safety
    /// As `rom_state_reset_sized`, with `state` a whole `RomState`.
    unsafe fn rom_state_reset(model: *const RomModel, state: *mut RomState) -> RomStatus {
        // SAFETY: the caller's guarantees; `state` holds size_of::<RomState>() bytes.
        unsafe { rom_state_reset_sized(model, state, size_of::<RomState>()) }
    }

    #[test]
    fn the_c_calls_compute_the_bits_of_model_step() {
        let spec = ModelSpec::random(11, Dims::STUDY);
        let forcing = random_forcing(12, &spec, 300);
        for (precision, c_precision) in [
            (Precision::F32, RomPrecision::F32),
            (Precision::Int8, RomPrecision::Int8),
            (Precision::Fixed16, RomPrecision::Fixed16),
            (Precision::Fixed8, RomPrecision::Fixed8),
        ] {
            let bytes = encode(&spec, precision).unwrap();
            let file = File::new(&bytes);
            let reference = StudyModel::from_bytes(&bytes).unwrap();
            let mut want = reference.new_state();
            let mut model = ZERO_MODEL;
            let mut state = ZERO_STATE;
            // SAFETY: every pointer is to a live, aligned local of the documented
            // size; the file outlives the model.
            unsafe {
                assert_eq!(
                    rom_model_init(file.ptr(), file.len, &mut model),
                    RomStatus::Ok
                );
                assert_eq!(rom_model_precision(&model), c_precision);
                assert_eq!(rom_model_dt_s(&model), reference.dt_s());
                assert_eq!(rom_state_reset(&model, &mut state), RomStatus::Ok);
                for u in forcing.chunks_exact(ROM_FORCING) {
                    let mut x = [0.0f32; ROM_OUTPUTS];
                    let mut z = [0.0f32; ROM_LATENT];
                    let st = rom_step(&model, &mut state, u.as_ptr(), x.as_mut_ptr());
                    assert_eq!(st, RomStatus::Ok);
                    assert_eq!(rom_state_latent(&state, z.as_mut_ptr()), RomStatus::Ok);
                    let u: [f32; ROM_FORCING] = u.try_into().unwrap();
                    let x_ref = *reference.step(&mut want, &u);
                    assert_eq!(x.map(f32::to_bits), x_ref.map(f32::to_bits));
                    assert_eq!(z.map(f32::to_bits), want.latent().map(f32::to_bits));
                }
                let mut name = [0 as c_char; 8];
                for i in 0..ROM_OUTPUTS {
                    let st = rom_dof_name(&model, i, name.as_mut_ptr(), name.len());
                    assert_eq!(st, RomStatus::Ok);
                    let got = core::ffi::CStr::from_ptr(name.as_ptr()).to_str().unwrap();
                    assert_eq!(Some(got), reference.dof_name(i));
                }
            }
        }
    }

    #[test]
    fn play_models_step_as_rom_infer_and_report_the_envelope() {
        // P = 4, 8 and 32 with an envelope, every precision: the C calls give the bits of
        // `Model::step` and the envelope status of the Rust state, step by step; a state reset
        // for another play count is refused; P = 3 is not one the API runs. The same with a
        // latent skip (format v4: 51 terms for P = 4, 195 with play × load products for P = 8,
        // 163 for P = 32: the cubic of the loads and the 128 play outputs alone, the layout of
        // rom-train's hysteretic default), and with a play mix (format v5, every precision),
        // which load and run through the same calls; P = 32 with both is that default's shape.
        let cases = [
            (4usize, false, false),
            (8, false, false),
            (32, false, false),
            (4, true, false),
            (8, true, false),
            (32, true, false),
            (8, false, true),
            (32, false, true),
            (4, true, true),
            (32, true, true),
        ];
        for (play, skip, mix) in cases {
            let mut spec = ModelSpec::random_with_play(21, Dims::STUDY, play, true);
            if skip {
                spec = spec.with_random_skip(23, play == 8);
                let terms = match play {
                    4 => 35 + 16,
                    8 => 35 + 4 * 32 + 32,
                    _ => 35 + 4 * play,
                };
                assert_eq!(spec.skip_terms(), terms, "{play}");
            }
            if mix {
                spec = spec.with_random_play_mix(24);
            }
            let forcing = random_forcing(22, &spec, 300);
            for precision in [
                Precision::F32,
                Precision::Int8,
                Precision::Fixed16,
                Precision::Fixed8,
            ] {
                let bytes = encode(&spec, precision).unwrap();
                assert_eq!(rom_infer::decode(&bytes).unwrap().0.skip.is_some(), skip);
                assert_eq!(bytes[4], if mix { 5 } else { 4 }, "format version");
                let file = File::new(&bytes);
                let mut model = ZERO_MODEL;
                let mut state = ZERO_STATE;
                let (mut outside, mut inside) = (0, 0);
                // SAFETY: every pointer is to a live, aligned local of the documented size;
                // the file outlives the model.
                unsafe {
                    assert_eq!(
                        rom_model_init(file.ptr(), file.len, &mut model),
                        RomStatus::Ok
                    );
                    assert_eq!(rom_model_play_count(&model), play as i32);
                    assert_eq!(rom_state_reset(&model, &mut state), RomStatus::Ok);
                    let mut e = RomEnvelope::None;
                    assert_eq!(rom_state_envelope(&state, &mut e), RomStatus::Ok);
                    assert_eq!(e, RomEnvelope::Inside);
                    let check =
                        |x: [f32; ROM_OUTPUTS],
                         e: RomEnvelope,
                         want: (&[f32; 62], EnvelopeStatus)| {
                            assert_eq!(x.map(f32::to_bits), want.0.map(f32::to_bits));
                            assert_eq!(e, RomEnvelope::from_status(want.1));
                        };
                    macro_rules! run {
                        ($p:literal) => {{
                            let reference =
                                rom_infer::StudyPlayModel::<$p>::from_bytes(&bytes).unwrap();
                            let mut want = reference.new_state();
                            for u in forcing.chunks_exact(ROM_FORCING) {
                                let mut x = [0.0f32; ROM_OUTPUTS];
                                let st = rom_step(&model, &mut state, u.as_ptr(), x.as_mut_ptr());
                                assert_eq!(st, RomStatus::Ok);
                                assert_eq!(rom_state_envelope(&state, &mut e), RomStatus::Ok);
                                let u: [f32; ROM_FORCING] = u.try_into().unwrap();
                                let x_ref = *reference.step(&mut want, &u);
                                check(x, e, (&x_ref, want.envelope()));
                                if want.outside_envelope() {
                                    outside += 1;
                                } else {
                                    inside += 1;
                                }
                            }
                        }};
                    }
                    match play {
                        4 => run!(4),
                        8 => run!(8),
                        _ => run!(32),
                    }
                    // A state of the study model (no play) with this model: refused.
                    let plain = encode(&ModelSpec::random(21, Dims::STUDY), precision).unwrap();
                    let plain_file = File::new(&plain);
                    let mut plain_model = ZERO_MODEL;
                    assert_eq!(
                        rom_model_init(plain_file.ptr(), plain_file.len, &mut plain_model),
                        RomStatus::Ok
                    );
                    assert_eq!(rom_model_play_count(&plain_model), 0);
                    let mut plain_state = ZERO_STATE;
                    assert_eq!(
                        rom_state_reset(&plain_model, &mut plain_state),
                        RomStatus::Ok
                    );
                    assert_eq!(rom_state_envelope(&plain_state, &mut e), RomStatus::Ok);
                    assert_eq!(e, RomEnvelope::None);
                    let mut x = [0.0f32; ROM_OUTPUTS];
                    let u = [1.0e6f32, 0.0, 0.0, 1.0e7];
                    assert_eq!(
                        rom_step(&model, &mut plain_state, u.as_ptr(), x.as_mut_ptr()),
                        RomStatus::StateModelMismatch
                    );
                }
                assert!(
                    outside > 0 && inside > 0,
                    "{play} {precision:?}: {outside} {inside}"
                );
            }
        }
        let three = encode(
            &ModelSpec::random_with_play(1, Dims::STUDY, 3, false),
            Precision::F32,
        )
        .unwrap();
        let file = File::new(&three);
        let mut model = ZERO_MODEL;
        // SAFETY: live, aligned locals; the file outlives the call.
        unsafe {
            assert_eq!(
                rom_model_init(file.ptr(), file.len, &mut model),
                RomStatus::FileUnsupportedPlayCount
            );
            assert_eq!(rom_model_play_count(&model), -1);
        }
    }

    #[test]
    fn a_p8_storage_runs_models_of_up_to_8_operators_and_refuses_32() {
        // A storage of ROM_STATE_P8_BYTES (a `rom_state_t` compiled with ROM_INFER_STATE_P8) at
        // the start of a larger buffer, with `out` right behind it: models of 0, 4 and 8
        // operators per channel reset and step in it bit for bit as in a full storage and
        // touch no byte past it; a 32-operator model is refused without a byte written; a
        // storage one byte short of the smallest state is refused too.
        use crate::{ROM_STATE_FULL_BYTES, ROM_STATE_P8_BYTES};
        #[repr(C, align(4))]
        struct Buffer([u8; ROM_STATE_FULL_BYTES]);
        const FILL: u8 = 0xa5;
        let out_end = ROM_STATE_P8_BYTES + ROM_OUTPUTS * size_of::<f32>();
        for play in [0usize, 4, 8, 32] {
            let spec = ModelSpec::random_with_play(31, Dims::STUDY, play, play > 0);
            let spec = if play == 32 {
                spec.with_random_skip(31, false).with_random_play_mix(31)
            } else {
                spec
            };
            let forcing = random_forcing(32, &spec, 100);
            let file = File::new(&encode(&spec, Precision::F32).unwrap());
            let mut model = ZERO_MODEL;
            let mut full = ZERO_STATE;
            let mut buffer = Buffer([FILL; ROM_STATE_FULL_BYTES]);
            let small = buffer.0.as_mut_ptr().cast::<RomState>();
            // SAFETY: `small` is 4-byte aligned with ROM_STATE_P8_BYTES writable bytes and
            // `out` the ROM_OUTPUTS floats after them, inside `buffer`; the other pointers are
            // to live, aligned locals; the file outlives the model.
            unsafe {
                let out = buffer.0.as_mut_ptr().add(ROM_STATE_P8_BYTES).cast::<f32>();
                assert_eq!(
                    rom_model_init(file.ptr(), file.len, &mut model),
                    RomStatus::Ok
                );
                let st = rom_state_reset_sized(&model, small, ROM_STATE_P8_BYTES);
                if play == 32 {
                    assert_eq!(st, RomStatus::StateTooSmall);
                    assert!(buffer.0.iter().all(|b| *b == FILL), "a refused reset wrote");
                    continue;
                }
                assert_eq!(st, RomStatus::Ok, "{play}");
                assert!(buffer.0[occupied(play as u32).unwrap()..ROM_STATE_P8_BYTES]
                    .iter()
                    .all(|b| *b == 0));
                assert_eq!(rom_state_reset(&model, &mut full), RomStatus::Ok);
                for u in forcing.chunks_exact(ROM_FORCING) {
                    let mut x = [0.0f32; ROM_OUTPUTS];
                    let (mut z, mut z_full) = ([0.0f32; ROM_LATENT], [0.0f32; ROM_LATENT]);
                    assert_eq!(rom_step(&model, small, u.as_ptr(), out), RomStatus::Ok);
                    assert_eq!(
                        rom_step(&model, &mut full, u.as_ptr(), x.as_mut_ptr()),
                        RomStatus::Ok
                    );
                    assert_eq!(rom_state_latent(small, z.as_mut_ptr()), RomStatus::Ok);
                    assert_eq!(rom_state_latent(&full, z_full.as_mut_ptr()), RomStatus::Ok);
                    let got = out.cast::<[f32; ROM_OUTPUTS]>().read();
                    assert_eq!(got.map(f32::to_bits), x.map(f32::to_bits), "{play}");
                    assert_eq!(z.map(f32::to_bits), z_full.map(f32::to_bits));
                }
                assert!(buffer.0[out_end..].iter().all(|b| *b == FILL), "{play}");
                if play == 0 {
                    let short = occupied(0).unwrap() - 1;
                    assert_eq!(
                        rom_state_reset_sized(&model, small, short),
                        RomStatus::StateTooSmall
                    );
                }
            }
        }
    }

    #[test]
    fn misuse_gives_its_status_and_changes_nothing() {
        let bytes = encode(&ModelSpec::random(3, Dims::STUDY), Precision::F32).unwrap();
        let file = File::new(&bytes);
        let mut model = ZERO_MODEL;
        let mut state = ZERO_STATE;
        let u = [1.0e6f32, -2.0e6, 3.0e7, -4.0e7];
        let mut x = [0.0f32; ROM_OUTPUTS];
        // SAFETY: pointers are NULL, or to live locals of the documented size
        // (misaligned ones inside larger locals), as each case states.
        unsafe {
            let zero = ZERO_MODEL;
            assert_eq!(
                rom_state_reset(&zero, &mut state),
                RomStatus::NotInitialised
            );
            assert_eq!(rom_model_dt_s(&zero), 0.0);
            assert_eq!(rom_model_precision(ptr::null()), RomPrecision::None);
            assert_eq!(
                rom_model_init(ptr::null(), file.len, &mut model),
                RomStatus::NullArgument
            );
            assert_eq!(
                rom_model_init(file.ptr().add(1), file.len - 1, &mut model),
                RomStatus::FileMisaligned
            );
            assert_eq!(
                rom_model_init(file.ptr(), 7, &mut model),
                RomStatus::FileTruncated
            );
            assert_eq!(
                rom_model_init(file.ptr(), usize::MAX, &mut model),
                RomStatus::FileTooLarge
            );
            assert_eq!(
                rom_model_init(file.ptr(), file.len, &mut model),
                RomStatus::Ok
            );
            let st = rom_step(&model, &mut state, u.as_ptr(), x.as_mut_ptr());
            assert_eq!(st, RomStatus::StateNotReset);
            assert_eq!(rom_state_reset(&model, &mut state), RomStatus::Ok);
            let misaligned = x.as_mut_ptr().cast::<u8>().add(2).cast::<f32>();
            let st = rom_step(&model, &mut state, u.as_ptr(), misaligned);
            assert_eq!(st, RomStatus::MisalignedArgument);
            let inside_state = ptr::addr_of_mut!(state).cast::<f32>();
            let st = rom_step(&model, &mut state, u.as_ptr(), inside_state);
            assert_eq!(st, RomStatus::Overlap);

            let before = state.bytes;
            let nan = [0.0f32, f32::NAN, 0.0, 0.0];
            let st = rom_step(&model, &mut state, nan.as_ptr(), x.as_mut_ptr());
            assert_eq!(st, RomStatus::NonFiniteForcing);
            assert_eq!(state.bytes, before);
            assert!(x.iter().all(|v| *v == 0.0), "a refused step wrote out");

            let mut short = [0x23 as c_char; 3];
            let st = rom_dof_name(&model, 9, short.as_mut_ptr(), 3); // "x10" needs 4
            assert_eq!(st, RomStatus::BufferTooShort);
            assert_eq!(short, [0, 0x23, 0x23]);
            let st = rom_dof_name(&model, ROM_OUTPUTS, short.as_mut_ptr(), 3);
            assert_eq!(st, RomStatus::IndexOutOfRange);

            // A failed re-init leaves no model behind.
            assert_eq!(
                rom_model_init(file.ptr(), 8, &mut model),
                RomStatus::FileTruncated
            );
            let st = rom_step(&model, &mut state, u.as_ptr(), x.as_mut_ptr());
            assert_eq!(st, RomStatus::NotInitialised);
        }
    }
}
