#!/usr/bin/env bash
# Checks rom-infer's C API end to end and prints the figures quoted in rom-infer/c/README.md:
#
#  1. host C test (gcc, x86-64, linked against the host librom_infer_c.a), under
#     AddressSanitizer + UndefinedBehaviorSanitizer and again under valgrind, built twice (the
#     default rom_state_t and the 816-byte one of ROM_INFER_STATE_P8): a 500 s run of the f32
#     and the int8 study model and of three play models (8 and 32 operators per channel, play
#     mix, envelope; the 32-operator one refused by the small storage; the 8-operator one also
#     with an inertia correction, format v6) equal to host rom-infer
#     bit for bit, and every bad input giving its own status code (test/host_test.c);
#  2. the C example firmware (example/main.c, Arm GNU toolchain, newlib) linked against the
#     Cortex-M4F staticlib, run under QEMU (mps2-an386): every output, latent and envelope bit
#     of 200 steps equal to host rom-infer for the f32 and int8 study models, the 8-operator
#     mixed model (also with the ROM_INFER_STATE_P8 storage, and with an inertia correction)
#     and the 32-operator mixed model of
#     the hysteretic default's shape (rom-infer's examples/make_model.rs); no panic handler linked;
#  3. the same run of the Rust firmware (rom-infer/firmware) for comparison where it has the
#     model (not for 32 operators): instructions per step (QEMU -icount, SysTick, calibrated),
#     flash and RAM side by side; the C firmware's instructions per step must be within 2 % of
#     the Rust firmware's.
#
# Usage: rom-infer/c/check.sh   (from anywhere; non-interactive, installs what it lacks)
# Exit status: 0 when every check passes.
set -euo pipefail
C="$(cd "$(dirname "$0")" && pwd)"
ROOT="$(cd "$C/../.." && pwd)"
FW="$ROOT/rom-infer/firmware"
OUT="$C/target/check"
TARGET=thumbv7em-none-eabihf

step() { printf '\n==> %s\n' "$*"; }
passed=0
failed=0
ok() { echo "OK $*"; passed=$((passed + 1)); }
bad() { echo "FAIL $*"; failed=$((failed + 1)); }

step "tools: $TARGET target, Arm GNU toolchain + newlib, QEMU, gcc, valgrind (installs what is missing)"
rustup target add "$TARGET" >/dev/null 2>&1 || rustup target add "$TARGET"
need=()
for p in gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm gcc valgrind; do
    dpkg -s "$p" >/dev/null 2>&1 || need+=("$p")
done
if [ ${#need[@]} -gt 0 ]; then
    export DEBIAN_FRONTEND=noninteractive
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get update -qq
    $SUDO apt-get install -y -qq "${need[@]}" >/dev/null
fi
mkdir -p "$OUT"

step "host: seeded random study models (among them the 32-operator mixed model of the hysteretic default's shape), forcing, expected outputs (rom-infer examples/make_model.rs)"
# 200 steps for the firmwares, 10 000 steps (500 s at the model's 0.05 s) for the host test.
# Dev profile: reuses the workspace's test build.
(cd "$ROOT" && cargo run --quiet --locked -p rom-infer --features std --example make_model -- "$OUT/models" 2026 200)
(cd "$ROOT" && cargo run --quiet --locked -p rom-infer --features std --example make_model -- "$OUT/models_500s" 2026 10000)
# The Rust firmware embeds its models from rom-infer/firmware/models (written by its own
# check.sh from the same seed): copy only what differs, so an up-to-date build stays cached.
mkdir -p "$FW/models"
for f in study_f32.postcard study_int8.postcard study_mix8_f32.postcard forcing.bin \
    expected_f32.txt expected_int8.txt expected_mix8_f32.txt study_inertia8_f32.postcard \
    expected_inertia8_f32.txt; do
    cmp -s "$OUT/models/$f" "$FW/models/$f" || cp "$OUT/models/$f" "$FW/models/$f"
done

step "host C test: 500 s bit for bit and every bad input, under ASan + UBSan, then valgrind"
(cd "$ROOT" && cargo build --quiet --locked -p rom-infer-c)
HOST_LIB="$ROOT/target/debug/librom_infer_c.a"
# On a hosted target the staticlib carries Rust's std runtime, which needs these system libraries.
HOST_LIBS=(-lgcc_s -lpthread -ldl -lm -lrt -lutil)
CFLAGS=(-std=c11 -g -O1 -Wall -Wextra -Werror -pedantic -I"$C")
M="$OUT/models_500s"
models=("$M/study_f32.postcard" "$M/study_int8.postcard" "$M/forcing.bin" "$M/expected_f32.txt"
    "$M/expected_int8.txt" "$M/study_mix8_f32.postcard" "$M/expected_mix8_f32.txt"
    "$M/study_mix32_f32.postcard" "$M/expected_mix32_f32.txt"
    "$M/study_inertia8_f32.postcard" "$M/expected_inertia8_f32.txt")
# The default rom_state_t, and the 816-byte one of a firmware that runs at most 8 operators.
for storage in full p8; do
    defines=()
    [ "$storage" = p8 ] && defines=(-DROM_INFER_STATE_P8)
    label="host C test ($storage rom_state_t)"
    gcc "${CFLAGS[@]}" "${defines[@]}" -fsanitize=address,undefined -fno-sanitize-recover=all \
        -fno-omit-frame-pointer "$C/test/host_test.c" "$HOST_LIB" "${HOST_LIBS[@]}" \
        -o "$OUT/host_test_${storage}_asan"
    log="$OUT/host_test_${storage}_asan.txt"
    if ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
        "$OUT/host_test_${storage}_asan" "${models[@]}" >"$log" 2>&1; then
        ok "$label under ASan + UBSan: $(tail -n 1 "$log")"
    else
        head -n 40 "$log"
        bad "$label under ASan + UBSan"
    fi
    # valgrind also sees reads and writes by the (uninstrumented) Rust code past a C heap
    # buffer, such as the play models' heap states of exactly sizeof(rom_state_t) bytes.
    gcc "${CFLAGS[@]}" "${defines[@]}" "$C/test/host_test.c" "$HOST_LIB" "${HOST_LIBS[@]}" \
        -o "$OUT/host_test_$storage"
    log="$OUT/host_test_${storage}_valgrind.txt"
    if valgrind --quiet --error-exitcode=99 "$OUT/host_test_$storage" "${models[@]}" >"$log" 2>&1; then
        ok "$label under valgrind: $(tail -n 1 "$log")"
    else
        head -n 40 "$log"
        bad "$label under valgrind"
    fi
    grep -E '^(host_test: rom_state_t|play )' "$log" || true
done

step "C firmware: staticlib for $TARGET (opt-level 3, LTO, one codegen unit: the Rust firmware's profile)"
# `cargo rustc --crate-type staticlib`: cargo applies LTO only when the library is built without
# its rlib crate type.
(cd "$ROOT" && CARGO_PROFILE_RELEASE_OPT_LEVEL=3 CARGO_PROFILE_RELEASE_LTO=true \
    CARGO_PROFILE_RELEASE_CODEGEN_UNITS=1 CARGO_PROFILE_RELEASE_DEBUG=true \
    CARGO_PROFILE_RELEASE_PANIC=abort \
    cargo rustc --quiet --locked --release -p rom-infer-c --lib --crate-type staticlib \
    --target "$TARGET" --target-dir "$C/target")
ARM_LIB="$C/target/$TARGET/release/librom_infer_c.a"
ARM_FLAGS=(-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16)

# size_of ELF: "<flash> <ram> <vector+text+rodata+exidx> <data> <bss+uninit>" in bytes.
footprint() {
    arm-none-eabi-size -A "$1" | awk '
        $1 == ".vector_table" || $1 == ".text" || $1 == ".rodata" || $1 == ".ARM.exidx" { ro += $2 }
        $1 == ".data" { data += $2 }
        $1 == ".bss" || $1 == ".uninit" { bss += $2 }
        END { print ro + data, data + bss, ro, data, bss }'
}
field() { sed -n "s/.*$2 \([0-9]*\) $3.*/\1/p" "$1" | head -n 1; }

# The staticlib's own code: the .text of its rom_infer_c object (rom-infer and core inlined by
# LTO), without compiler_builtins.
lib_text=$(cd "$OUT" && rm -rf libobj && mkdir libobj && cd libobj && ar x "$ARM_LIB" \
    $(ar t "$ARM_LIB" | grep '^rom_infer_c') && arm-none-eabi-size -A ./*.o |
    awk '$1 ~ /^\.text/ { t += $2 } END { print t }')
echo "staticlib .text (rom_infer_c object, engines for 0, 4, 8 and 32 operators per channel): $lib_text B"

declare -A insn flash ram stack_step stack_all state_bytes
# c_run NAME [storage]: the C firmware with models/study_NAME.postcard (storage p8: compiled
# with ROM_INFER_STATE_P8) under QEMU, its step lines against host rom-infer's.
c_run() {
    local name=$1 storage=${2:-full} defines=() key
    key="c_$name${2:+_$2}"
    [ "$storage" = p8 ] && defines=(-DROM_INFER_STATE_P8)
    local model="$OUT/models/study_$name.postcard" want_precision=F32
    case "$name" in *int8) want_precision=Int8 ;; esac
    local tag="$name, $storage rom_state_t"

    step "C firmware ($tag): build and run under QEMU (-icount shift=0)"
    local elf="$OUT/c_firmware_$name${2:+_$2}.elf"
    arm-none-eabi-gcc "${ARM_FLAGS[@]}" -std=c11 -O2 -g -Wall -Wextra -Werror \
        -ffunction-sections -fdata-sections -I"$C" -I"$C/example" "${defines[@]}" \
        -DROM_MODEL_PATH="\"$model\"" -DROM_FORCING_PATH="\"$OUT/models/forcing.bin\"" \
        "$C/example/main.c" "$C/example/startup.c" "$C/example/blobs.S" "$ARM_LIB" \
        -nostartfiles -T "$C/example/link.ld" -Wl,--gc-sections -Wl,-z,noexecstack --specs=nano.specs \
        --specs=nosys.specs -o "$elf"
    local run="$OUT/c_qemu_$name${2:+_$2}.txt"
    timeout 300 qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic \
        -semihosting-config enable=on,target=native -icount shift=0 -kernel "$elf" >"$run" || true
    grep -v '^S[0-9]' "$run" || true
    grep '^S[0-9]' "$run" >"$OUT/c_steps_$name${2:+_$2}.txt" || true
    local steps
    steps=$(wc -l <"$OUT/models/expected_$name.txt")
    if ! grep -q "^MODEL $want_precision " "$run"; then
        bad "C firmware ($tag): did not run the $want_precision model"
    elif cmp -s "$OUT/c_steps_$name${2:+_$2}.txt" "$OUT/models/expected_$name.txt"; then
        ok "C firmware ($tag): $steps steps × (62 outputs + 4 latents$(grep -q '^PLAY .*envelope yes' "$run" && echo ' + envelope flag')) bit-identical to host rom-infer"
    else
        bad "C firmware ($tag): QEMU output differs from host rom-infer:"
        diff "$OUT/c_steps_$name${2:+_$2}.txt" "$OUT/models/expected_$name.txt" | head -n 6 | cut -c1-160
    fi
    # The staticlib brings a panic handler; with LTO it becomes core::panicking::panic_fmt, which
    # the linker keeps only if some code path can reach it.
    local panics
    panics=$(arm-none-eabi-nm -C "$elf" | grep -E 'core::panicking|slice_index_fail|panic_bounds' || true)
    if [ -n "$panics" ]; then
        bad "C firmware ($tag): a path to the panic handler is linked:"
        echo "$panics"
    else
        ok "C firmware ($tag): no path to the panic handler linked"
    fi
    insn[$key]=$(sed -n 's/.* \([0-9]*\) instructions\/step.*/\1/p' "$run")
    local f r
    read -r f r _ <<<"$(footprint "$elf")"
    flash[$key]=$f
    ram[$key]=$r
    stack_step[$key]=$(field "$run" "STACK step" "bytes")
    stack_all[$key]=$(field "$run" "high-water" "bytes")
    state_bytes[$key]=$(field "$run" "SIZE rom_state_t" "bytes")
}

# rust_run NAME FEATURE...: the Rust firmware with the same model, its bits against the C
# firmware's, and the C firmware's instructions per step within 2 % of its own.
rust_run() {
    local name=$1 features=()
    shift
    [ $# -gt 0 ] && features=(--features "$(IFS=,; echo "$*")")
    step "Rust firmware ($name), the reference: build and run under QEMU"
    (cd "$FW" && cargo build --quiet --locked --release --target-dir "$FW/target" "${features[@]}")
    local rust_elf="$OUT/rust_firmware_$name.elf"
    cp "$FW/target/$TARGET/release/rom-infer-firmware" "$rust_elf"
    local rust_run="$OUT/rust_qemu_$name.txt"
    timeout 300 qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic \
        -semihosting-config enable=on,target=native -icount shift=0 -kernel "$rust_elf" >"$rust_run" || true
    grep -v '^S[0-9]' "$rust_run" || true
    if grep '^S[0-9]' "$rust_run" | cmp -s - "$OUT/c_steps_$name.txt"; then
        ok "Rust and C firmware ($name): identical output bits"
    else
        bad "Rust and C firmware ($name): output bits differ"
    fi
    local k="rust_$name" f r
    insn[$k]=$(sed -n 's/.* \([0-9]*\) instructions\/step.*/\1/p' "$rust_run")
    read -r f r _ <<<"$(footprint "$rust_elf")"
    flash[$k]=$f
    ram[$k]=$r
    stack_step[$k]=$(field "$rust_run" "STACK step" "bytes")
    stack_all[$k]=$(field "$rust_run" "high-water" "bytes")
    local c=${insn[c_$name]:-0} rr=${insn[$k]:-0}
    if [ "$rr" -gt 0 ] && [ "$c" -gt 0 ] && [ $((c * 100)) -le $((rr * 102)) ]; then
        ok "C firmware ($name): $c instructions per step, Rust firmware $rr (within 2 %)"
    else
        bad "C firmware ($name): $c instructions per step, Rust firmware $rr (target: within 2 %)"
    fi
}

c_run f32
rust_run f32
c_run int8
rust_run int8 int8
# 8 play operators per channel with a play mix, an envelope and a 67-term skip (rom-infer's
# make_model), also in the 816-byte storage; the same model with an inertia correction (format
# v6); then the 32-operator model, which the Rust firmware does not embed.
c_run mix8_f32
rust_run mix8_f32 mix8
c_run mix8_f32 p8
c_run inertia8_f32
rust_run inertia8_f32 inertia8
c_run mix32_f32

step "C API against the Rust firmware (QEMU mps2-an386, Cortex-M4F; bytes)"
printf '%-18s %10s %9s %9s %7s %11s %12s %12s\n' "" "insn/step" "C/Rust" "flash" "RAM" "rom_state_t" "stack step" "stack total"
for k in rust_f32 c_f32 rust_int8 c_int8 rust_mix8_f32 c_mix8_f32 c_mix8_f32_p8 rust_inertia8_f32 \
    c_inertia8_f32 c_mix32_f32; do
    ratio=""
    base=${k#c_}
    base=${base%_p8}
    if [ "${k%%_*}" = c ] && [ -n "${insn[rust_$base]:-}" ]; then
        ratio=$(awk -v c="${insn[$k]:-0}" -v r="${insn[rust_$base]:-1}" 'BEGIN { printf "%+.2f %%", (c / r - 1) * 100 }')
    fi
    printf '%-18s %10s %9s %9s %7s %11s %12s %12s\n' "$k" "${insn[$k]:-?}" "$ratio" \
        "${flash[$k]:-?}" "${ram[$k]:-?}" "${state_bytes[$k]:--}" "${stack_step[$k]:-?}" "${stack_all[$k]:-?}"
done
echo "flash: vector table + text + rodata (model file and forcing included) + .data image;"
echo "RAM: .data + .bss (the C firmware keeps model and state there, the Rust one on its stack)."

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
