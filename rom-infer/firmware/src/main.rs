//! Runs the ssi-rom ROM on a Cortex-M4F (QEMU `mps2-an386`, target `thumbv7em-none-eabihf`) or
//! a Cortex-M0 (QEMU `microbit`, nRF51, target `thumbv6m-none-eabi`, no FPU: f32 in software)
//! and reports over semihosting:
//!
//! - `S<k> <62 output bits> | <4 latent bits>`: every step of a fixed forcing sequence, as hex
//!   f32 bit patterns, for a bit-for-bit comparison with host rom-infer (`check.sh`);
//! - `INSN`: instructions per step, from SysTick under `qemu -icount shift=0` (see below);
//! - `STACK`/`SIZE`: stack high-water marks (whole program, and `step` alone) and type sizes.
//!
//! The model and the forcing are embedded with `include_bytes!` from `models/`, which
//! `examples/make_model.rs` of rom-infer writes (features `int8`, `fixed16`, `fixed8` pick
//! those models, f32 otherwise). The step is the `#[no_mangle]` function `rom_step`, so
//! `check.sh` can find its code in the disassembly.
#![no_std]
#![no_main]

use core::fmt::{self, Write};

use cortex_m::peripheral::{syst::SystClkSource, SYST};
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hio};
use rom_infer::{Aligned, StudyPlayModel, StudyPlayState};

/// Play operators per forcing channel of the embedded model: 8 with feature `play8` (the model
/// with play operators and a training envelope), `mix8` (the same with a play mix) or
/// `inertia8` (that with an inertia correction), else the study's 0.
#[cfg(any(feature = "play8", feature = "mix8", feature = "inertia8"))]
const PLAY: usize = 8;
#[cfg(not(any(feature = "play8", feature = "mix8", feature = "inertia8")))]
const PLAY: usize = 0;
type Model<'a> = StudyPlayModel<'a, PLAY>;
type State = StudyPlayState<PLAY>;

/// The embedded model file (`Aligned`: it is used in place, and its f32 arrays need 4-byte
/// alignment): `models/study_<precision>.postcard`, with feature `play8`
/// `models/study_play8_<precision>.postcard`, with `mix8` `models/study_mix8_<precision>.postcard`,
/// with `inertia8` `models/study_inertia8_<precision>.postcard`.
/// Only the selected file is read, so the others need not exist.
macro_rules! model {
    ($($precision:literal if $cfg:meta;)*) => {$(
        #[cfg(all($cfg, not(any(feature = "play8", feature = "mix8", feature = "inertia8"))))]
        static MODEL: &Aligned<[u8]> =
            &Aligned(*include_bytes!(concat!("../models/study_", $precision, ".postcard")));
        #[cfg(all($cfg, feature = "play8"))]
        static MODEL: &Aligned<[u8]> =
            &Aligned(*include_bytes!(concat!("../models/study_play8_", $precision, ".postcard")));
        #[cfg(all($cfg, feature = "mix8", not(feature = "play8")))]
        static MODEL: &Aligned<[u8]> =
            &Aligned(*include_bytes!(concat!("../models/study_mix8_", $precision, ".postcard")));
        #[cfg(all($cfg, feature = "inertia8", not(any(feature = "play8", feature = "mix8"))))]
        static MODEL: &Aligned<[u8]> = &Aligned(*include_bytes!(concat!(
            "../models/study_inertia8_",
            $precision,
            ".postcard"
        )));
    )*};
}
model! {
    "f32" if not(any(feature = "int8", feature = "fixed16", feature = "fixed8"));
    "int8" if feature = "int8";
    "fixed16" if feature = "fixed16";
    "fixed8" if feature = "fixed8";
}
/// Forcing, `[step][fx, fy, mx, my]` as little-endian f32 (N, N, N·m, N·m).
static FORCING: &[u8] = include_bytes!("../models/forcing.bin");

/// One output line, formatted in RAM and sent with a single semihosting call.
struct Line {
    buf: [u8; 720],
    len: usize,
}

impl Write for Line {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let end = self.len + s.len();
        let dst = self.buf.get_mut(self.len..end).ok_or(fmt::Error)?;
        dst.copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

fn forcing_at(chunk: &[u8]) -> [f32; 4] {
    let mut forcing = [0.0f32; 4];
    for (v, b) in forcing.iter_mut().zip(chunk.chunks_exact(4)) {
        *v = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    }
    forcing
}

fn fail(out: &mut hio::HostStream, what: fmt::Arguments<'_>) -> ! {
    let _ = writeln!(out, "ERROR {what}");
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::nop();
    }
}

/// One ROM step, kept out of line so that its code is one symbol in the disassembly.
#[no_mangle]
#[inline(never)]
pub fn rom_step<'s>(
    model: &Model<'_>,
    state: &'s mut State,
    forcing: &[f32; 4],
) -> &'s [f32; 62] {
    model.step(state, forcing)
}

/// Exactly `2 · n` instructions (`subs` + `bne` per iteration), to calibrate SysTick ticks
/// against instructions.
#[inline(never)]
fn spin(n: u32) {
    // SAFETY: a register-only countdown loop; touches no memory and no stack. r0, a low
    // register, so the Thumb-1 `subs` encoding of the Cortex-M0 exists too.
    unsafe {
        core::arch::asm!("1:", "subs r0, r0, #1", "bne 1b", inout("r0") n => _, options(nomem, nostack));
    }
}

/// SysTick ticks (core clock, 24-bit down-counter) spent in `f`.
fn ticks(syst: &mut SYST, f: impl FnOnce()) -> u32 {
    syst.clear_current();
    let start = SYST::get_current();
    f();
    let end = SYST::get_current();
    start.wrapping_sub(end) & 0x00ff_ffff
}

extern "C" {
    static _stack_start: u32;
    static _stack_end: u32;
}

fn stack_bounds() -> (usize, usize) {
    // Only the addresses of the linker symbols are taken, never their values (safe since
    // Rust 1.82 for `addr_of!` on an extern static).
    (
        core::ptr::addr_of!(_stack_end) as usize,
        core::ptr::addr_of!(_stack_start) as usize,
    )
}

/// Lowest address whose word no longer holds the paint, scanning up from `from`.
fn first_unpainted(from: usize, to: usize) -> usize {
    let mut p = from;
    while p < to {
        // SAFETY: `from..to` lies inside the RAM stack region given by the linker script.
        let w = unsafe { core::ptr::read_volatile(p as *const u32) };
        if w != cortex_m_rt::STACK_PAINT_VALUE {
            break;
        }
        p += 4;
    }
    p
}

/// Bytes of stack `f` uses below the caller's frame: repaints the free stack (cortex-m-rt
/// painted it at reset, but earlier calls scrubbed part of it), runs `f`, scans.
#[inline(never)]
fn stack_used_by(f: impl FnOnce()) -> usize {
    let (lo, _) = stack_bounds();
    let sp = cortex_m::register::msp::read() as usize;
    // Paint up to just below the current SP (the loop below calls nothing); usage is counted
    // from SP, so it includes the call into `f` (a few words of overcount).
    let top = sp - 32;
    let mut p = lo;
    while p < top {
        // SAFETY: `lo..top` is unused stack below the live frames; nothing else owns it.
        unsafe { core::ptr::write_volatile(p as *mut u32, cortex_m_rt::STACK_PAINT_VALUE) };
        p += 4;
    }
    f();
    sp - first_unpainted(lo, top)
}

#[entry]
fn main() -> ! {
    let mut out = match hio::hstdout() {
        Ok(o) => o,
        Err(()) => loop {
            cortex_m::asm::nop();
        },
    };
    let mut core = match cortex_m::Peripherals::take() {
        Some(c) => c,
        None => fail(&mut out, format_args!("peripherals taken twice")),
    };
    let model = match Model::from_bytes(&MODEL.0) {
        Ok(m) => m,
        Err(e) => fail(&mut out, format_args!("model rejected: {e}")),
    };
    let _ = writeln!(
        out,
        "MODEL {:?} {} bytes, dt {} us, {} steps",
        model.precision(),
        MODEL.0.len(),
        // Integer microseconds: keeps float formatting (≈ 10 KB of code) out of the image.
        (model.dt_s() * 1.0e6) as u32,
        FORCING.len() / 16
    );

    // 1. Every step of the forcing sequence, as bits.
    let mut state: State = model.new_state();
    for (k, chunk) in FORCING.chunks_exact(16).enumerate() {
        let x = rom_step(&model, &mut state, &forcing_at(chunk));
        let mut line = Line {
            buf: [0; 720],
            len: 0,
        };
        let _ = write!(line, "S{k:04}");
        for v in x {
            let _ = write!(line, " {:08x}", v.to_bits());
        }
        let _ = write!(line, " |");
        for z in state.latent() {
            let _ = write!(line, " {:08x}", z.to_bits());
        }
        if model.has_envelope() {
            let _ = write!(line, " | {}", u8::from(state.outside_envelope()));
        }
        let _ = writeln!(line);
        let _ = out.write_all(line.buf.get(..line.len).unwrap_or(&[]));
    }

    // 2. Instructions per step. Under `-icount shift=0` QEMU's virtual clock advances 1 ns per
    // instruction and SysTick (core clock) counts virtual time, so ticks are proportional to
    // instructions; the factor is calibrated with a loop of exactly 2 000 000 instructions.
    // Each step is timed on its own (the 24-bit counter would wrap over 200 soft-float steps
    // on the Cortex-M0) and the ticks summed.
    let syst = &mut core.SYST;
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(0x00ff_ffff);
    syst.clear_current();
    syst.enable_counter();
    let calib = ticks(syst, || spin(1_000_000));
    let empty = ticks(syst, || {});
    model.reset(&mut state);
    let steps = FORCING.len() / 16;
    let mut run = 0u64;
    for chunk in FORCING.chunks_exact(16) {
        let forcing = forcing_at(chunk);
        run += u64::from(
            ticks(syst, || {
                rom_step(&model, &mut state, &forcing);
            })
            .saturating_sub(empty),
        );
    }
    let per_step = run * 2_000_000 / u64::from(calib.max(1)) / steps.max(1) as u64;
    let _ = writeln!(
        out,
        "INSN calibration {calib} ticks per 2000000 instructions, empty {empty} ticks, \
         {steps} steps {run} ticks, {per_step} instructions/step (incl. forcing decode)"
    );
    let _ = writeln!(out, "CHECK last x0 {:08x}", state.output()[0].to_bits());

    // 3. RAM: stack of one step, whole-program high-water mark, type sizes.
    let step_stack = stack_used_by(|| {
        let x = rom_step(&model, &mut state, &[1.0e6, -2.0e6, 3.0e7, -4.0e7]);
        core::hint::black_box(x);
    });
    let (lo, hi) = stack_bounds();
    let high_water = hi - first_unpainted(lo, hi);
    let _ = writeln!(
        out,
        "STACK step {step_stack} bytes, program high-water {high_water} bytes"
    );
    let _ = writeln!(
        out,
        "SIZE State {} bytes, Model {} bytes",
        core::mem::size_of::<State>(),
        core::mem::size_of::<Model<'static>>()
    );
    debug::exit(debug::EXIT_SUCCESS);
    loop {
        cortex_m::asm::nop();
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::nop();
    }
}
