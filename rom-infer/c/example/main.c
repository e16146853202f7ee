/* Runs the ssi-rom ROM from C on a Cortex-M4F (QEMU mps2-an386) through rom_infer.h and
 * librom_infer_c.a, and reports over semihosting, in the line format of the Rust firmware
 * (rom-infer/firmware/src/main.rs) so check.sh compares both with host rom-infer:
 *
 *   MODEL <precision> <bytes> bytes, dt <us> us, <steps> steps
 *   PLAY <n> operators per channel, envelope <yes|no>
 *   S<k> <62 output bits> | <4 latent bits>     every step, f32 bit patterns in hex, and for
 *                                               a model with an envelope " | 1" outside it,
 *                                               " | 0" inside
 *   INSN ...                                    instructions per step (SysTick under -icount)
 *   STACK / SIZE                                stack high-water marks, storage sizes
 *
 * The model file and the forcing (LE f32 [step][fx, fy, mx, my]) are embedded by blobs.S. */
#include <stddef.h>
#include <stdint.h>

#include "board.h"
#include "rom_infer.h"
#include "semihost.h"

extern const uint8_t rom_model_file[], rom_model_file_end[];
extern const float rom_forcing[];
extern const uint8_t rom_forcing_end[];

/* Static storage: the sizes come from the header, nothing is allocated. */
static rom_model_t model;
static rom_state_t state;
static float out[ROM_OUTPUTS];

static uintptr_t console;

/* One output line, built in RAM and written with a single semihosting call. */
static struct {
    char buf[720];
    size_t len;
} line;

static void put_str(const char *s)
{
    while (*s != '\0' && line.len < sizeof line.buf) {
        line.buf[line.len++] = *s++;
    }
}

static void put_u32(uint32_t v)
{
    char digits[10];
    size_t n = 0;
    do {
        digits[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v != 0u);
    while (n > 0u && line.len < sizeof line.buf) {
        line.buf[line.len++] = digits[--n];
    }
}

/* At least `width` digits, zero-padded (the Rust firmware's `{k:04}`). */
static void put_u32_padded(uint32_t v, uint32_t width)
{
    uint32_t digits = 1;
    for (uint32_t t = v / 10u; t != 0u; t /= 10u) {
        digits++;
    }
    for (; digits < width; digits++) {
        put_str("0");
    }
    put_u32(v);
}

/* The bit pattern of `x` as eight lowercase hex digits (the Rust firmware's `{:08x}`). */
static void put_bits(float x)
{
    union {
        float f;
        uint32_t u;
    } bits = {.f = x};
    static const char hex[] = "0123456789abcdef";
    for (int shift = 28; shift >= 0 && line.len < sizeof line.buf; shift -= 4) {
        line.buf[line.len++] = hex[(bits.u >> shift) & 0xFu];
    }
}

static void flush(void)
{
    semihost_write(console, line.buf, line.len);
    line.len = 0;
}

static int fail(const char *what, rom_status status)
{
    put_str("ERROR ");
    put_str(what);
    put_str(": ");
    put_str(rom_status_str(status));
    put_str("\n");
    flush();
    return 1;
}

/* SysTick, core clock source, 24-bit down-counter. */
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

/* Exactly 2 * n instructions (subs + bne per iteration), to calibrate ticks against
 * instructions. */
__attribute__((noinline)) static void spin(uint32_t n)
{
    __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n));
}

static uint32_t elapsed(uint32_t start, uint32_t end)
{
    return (start - end) & 0x00FFFFFFu;
}

/* The timed run: every step of the forcing, as a control loop would call it. */
__attribute__((noinline)) static rom_status run_all(size_t steps)
{
    rom_status status = ROM_STATUS_OK;
    for (size_t k = 0; k < steps && status == ROM_STATUS_OK; k++) {
        status = rom_step(&model, &state, &rom_forcing[4 * k], out);
    }
    return status;
}

static uintptr_t first_unpainted(uintptr_t from, uintptr_t to)
{
    uintptr_t p = from;
    while (p < to && *(volatile const uint32_t *)p == STACK_PAINT) {
        p += 4;
    }
    return p;
}

/* Bytes of stack one rom_step uses below this frame: repaints the free stack, steps, scans. */
__attribute__((noinline)) static uint32_t stack_of_one_step(void)
{
    static const float forcing[ROM_FORCING] = {1.0e6f, -2.0e6f, 3.0e7f, -4.0e7f};
    const uintptr_t lo = (uintptr_t)&_stack_bottom;
    const uintptr_t sp = current_sp();
    const uintptr_t top = sp - 32;
    for (uintptr_t p = lo; p < top; p += 4) {
        *(volatile uint32_t *)p = STACK_PAINT;
    }
    (void)rom_step(&model, &state, forcing, out);
    return (uint32_t)(sp - first_unpainted(lo, top));
}

int main(void)
{
    console = semihost_stdout();
    const size_t file_len = (size_t)(rom_model_file_end - rom_model_file);
    const size_t steps = (size_t)(rom_forcing_end - (const uint8_t *)rom_forcing) / 16u;

    rom_status status = rom_model_init(rom_model_file, file_len, &model);
    if (status != ROM_STATUS_OK) {
        return fail("model rejected", status);
    }
    put_str("MODEL ");
    switch (rom_model_precision(&model)) {
    case ROM_PRECISION_F32:
        put_str("F32");
        break;
    case ROM_PRECISION_INT8:
        put_str("Int8");
        break;
    default:
        put_str("other");
        break;
    }
    put_str(" ");
    put_u32((uint32_t)file_len);
    put_str(" bytes, dt ");
    /* Integer microseconds, as the Rust firmware prints them. */
    put_u32((uint32_t)(rom_model_dt_s(&model) * 1.0e6f));
    put_str(" us, ");
    put_u32((uint32_t)steps);
    put_str(" steps\n");
    flush();

    /* 1. Every step of the forcing sequence, as bits. */
    status = rom_state_reset(&model, &state);
    if (status != ROM_STATUS_OK) {
        return fail("reset", status);
    }
    /* A reset state reports "inside" for a model with an envelope, "none" without one. */
    rom_envelope envelope = ROM_ENVELOPE_NONE;
    status = rom_state_envelope(&state, &envelope);
    if (status != ROM_STATUS_OK) {
        return fail("envelope", status);
    }
    const int has_envelope = envelope != ROM_ENVELOPE_NONE;
    put_str("PLAY ");
    put_u32((uint32_t)rom_model_play_count(&model));
    put_str(" operators per channel, envelope ");
    put_str(has_envelope ? "yes\n" : "no\n");
    flush();
    for (size_t k = 0; k < steps; k++) {
        float z[ROM_LATENT];
        status = rom_step(&model, &state, &rom_forcing[4 * k], out);
        if (status == ROM_STATUS_OK) {
            status = rom_state_latent(&state, z);
        }
        if (status == ROM_STATUS_OK && has_envelope) {
            status = rom_state_envelope(&state, &envelope);
        }
        if (status != ROM_STATUS_OK) {
            return fail("step", status);
        }
        put_str("S");
        put_u32_padded((uint32_t)k, 4);
        for (size_t i = 0; i < ROM_OUTPUTS; i++) {
            put_str(" ");
            put_bits(out[i]);
        }
        put_str(" |");
        for (size_t i = 0; i < ROM_LATENT; i++) {
            put_str(" ");
            put_bits(z[i]);
        }
        if (has_envelope) {
            put_str(envelope >= ROM_ENVELOPE_OUTSIDE_ELLIPSOID ? " | 1" : " | 0");
        }
        put_str("\n");
        flush();
    }

    /* 2. Instructions per step. Under `-icount shift=0` QEMU's virtual clock advances 1 ns per
     * instruction and SysTick (core clock) counts virtual time, so ticks are proportional to
     * instructions; the factor is calibrated with a loop of exactly 2 000 000 instructions. */
    SYST_RVR = 0x00FFFFFFu;
    SYST_CVR = 0;
    SYST_CSR = 0x5u; /* ENABLE | CLKSOURCE = core */
    SYST_CVR = 0;
    uint32_t start = SYST_CVR;
    spin(1000000u);
    const uint32_t calib = elapsed(start, SYST_CVR);
    SYST_CVR = 0;
    start = SYST_CVR;
    const uint32_t empty = elapsed(start, SYST_CVR);
    status = rom_state_reset(&model, &state);
    if (status != ROM_STATUS_OK) {
        return fail("reset", status);
    }
    SYST_CVR = 0;
    start = SYST_CVR;
    status = run_all(steps);
    const uint32_t run = elapsed(start, SYST_CVR);
    if (status != ROM_STATUS_OK) {
        return fail("timed step", status);
    }
    const uint64_t per_step = (uint64_t)(run > empty ? run - empty : 0u) * 2000000u /
                              (calib > 0u ? calib : 1u) / (steps > 0u ? steps : 1u);
    put_str("INSN calibration ");
    put_u32(calib);
    put_str(" ticks per 2000000 instructions, empty ");
    put_u32(empty);
    put_str(" ticks, ");
    put_u32((uint32_t)steps);
    put_str(" steps ");
    put_u32(run);
    put_str(" ticks, ");
    put_u32((uint32_t)per_step);
    put_str(" instructions/step (incl. call and checks)\n");
    put_str("CHECK last x0 ");
    put_bits(out[0]);
    put_str("\n");
    flush();

    /* 3. RAM: stack of one step, whole-program high-water mark, storage sizes. */
    const uint32_t step_stack = stack_of_one_step();
    const uintptr_t lo = (uintptr_t)&_stack_bottom;
    const uintptr_t hi = (uintptr_t)&_stack_top;
    put_str("STACK step ");
    put_u32(step_stack);
    put_str(" bytes, program high-water ");
    put_u32((uint32_t)(hi - first_unpainted(lo, hi)));
    put_str(" bytes\n");
    put_str("SIZE rom_state_t ");
    put_u32((uint32_t)sizeof(rom_state_t));
    put_str(" bytes, rom_model_t ");
    put_u32((uint32_t)sizeof(rom_model_t));
    put_str(" bytes\n");
    flush();
    return 0;
}
