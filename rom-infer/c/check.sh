#!/usr/bin/env bash
# Checks rom-infer's C API end to end and prints the figures quoted in rom-infer/c/README.md:
#
#  1. host C test (gcc, x86-64, linked against the host librom_infer_c.a), under
#     AddressSanitizer + UndefinedBehaviorSanitizer and again under valgrind: a 500 s run of the
#     f32 and the int8 study model equal to host rom-infer bit for bit, and every bad input
#     giving its own status code (test/host_test.c);
#  2. the C example firmware (example/main.c, Arm GNU toolchain, newlib) linked against the
#     Cortex-M4F staticlib, run under QEMU (mps2-an386): every output and latent bit of 200 steps
#     equal to host rom-infer, f32 and int8; no panic handler linked;
#  3. the same run of the Rust firmware (rom-infer/firmware) for comparison: instructions per
#     step (QEMU -icount, SysTick, calibrated), flash and RAM side by side; the C firmware's
#     instructions per step must be within 2 % of the Rust firmware's.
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

step "host: seeded random study model (f32 + int8), forcing, expected outputs (rom-infer examples/make_model.rs)"
# 200 steps for the firmwares, 10 000 steps (500 s at the model's 0.05 s) for the host test.
# Dev profile: reuses the workspace's test build.
(cd "$ROOT" && cargo run --quiet --locked -p rom-infer --features std --example make_model -- "$OUT/models" 2026 200)
(cd "$ROOT" && cargo run --quiet --locked -p rom-infer --features std --example make_model -- "$OUT/models_500s" 2026 10000)
# The Rust firmware embeds its models from rom-infer/firmware/models (written by its own
# check.sh from the same seed): copy only what differs, so an up-to-date build stays cached.
mkdir -p "$FW/models"
for f in study_f32.postcard study_int8.postcard forcing.bin expected_f32.txt expected_int8.txt; do
    cmp -s "$OUT/models/$f" "$FW/models/$f" || cp "$OUT/models/$f" "$FW/models/$f"
done

step "host C test: 500 s bit for bit and every bad input, under ASan + UBSan, then valgrind"
(cd "$ROOT" && cargo build --quiet --locked -p rom-infer-c)
HOST_LIB="$ROOT/target/debug/librom_infer_c.a"
# On a hosted target the staticlib carries Rust's std runtime, which needs these system libraries.
HOST_LIBS=(-lgcc_s -lpthread -ldl -lm -lrt -lutil)
CFLAGS=(-std=c11 -g -O1 -Wall -Wextra -Werror -pedantic -I"$C")
models=("$OUT/models_500s/study_f32.postcard" "$OUT/models_500s/study_int8.postcard"
    "$OUT/models_500s/forcing.bin" "$OUT/models_500s/expected_f32.txt"
    "$OUT/models_500s/expected_int8.txt")
gcc "${CFLAGS[@]}" -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer \
    "$C/test/host_test.c" "$HOST_LIB" "${HOST_LIBS[@]}" -o "$OUT/host_test_asan"
if ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    "$OUT/host_test_asan" "${models[@]}" >"$OUT/host_test_asan.txt" 2>&1; then
    ok "host C test under ASan + UBSan: $(tail -n 1 "$OUT/host_test_asan.txt")"
else
    cat "$OUT/host_test_asan.txt" | head -n 40
    bad "host C test under ASan + UBSan"
fi
# valgrind also sees reads and writes by the (uninstrumented) Rust code past a C heap buffer.
gcc "${CFLAGS[@]}" "$C/test/host_test.c" "$HOST_LIB" "${HOST_LIBS[@]}" -o "$OUT/host_test"
if valgrind --quiet --error-exitcode=99 "$OUT/host_test" "${models[@]}" >"$OUT/host_test_valgrind.txt" 2>&1; then
    ok "host C test under valgrind: $(tail -n 1 "$OUT/host_test_valgrind.txt")"
else
    cat "$OUT/host_test_valgrind.txt" | head -n 40
    bad "host C test under valgrind"
fi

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

declare -A insn flash ram stack_step stack_all
for precision in f32 int8; do
    model="$OUT/models/study_$precision.postcard"
    want_precision=$([ "$precision" = int8 ] && echo Int8 || echo F32)

    step "C firmware ($precision): build and run under QEMU (-icount shift=0)"
    elf="$OUT/c_firmware_$precision.elf"
    arm-none-eabi-gcc "${ARM_FLAGS[@]}" -std=c11 -O2 -g -Wall -Wextra -Werror \
        -ffunction-sections -fdata-sections -I"$C" -I"$C/example" \
        -DROM_MODEL_PATH="\"$model\"" -DROM_FORCING_PATH="\"$OUT/models/forcing.bin\"" \
        "$C/example/main.c" "$C/example/startup.c" "$C/example/blobs.S" "$ARM_LIB" \
        -nostartfiles -T "$C/example/link.ld" -Wl,--gc-sections -Wl,-z,noexecstack --specs=nano.specs \
        --specs=nosys.specs -o "$elf"
    run="$OUT/c_qemu_$precision.txt"
    timeout 120 qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic \
        -semihosting-config enable=on,target=native -icount shift=0 -kernel "$elf" >"$run" || true
    grep -v '^S[0-9]' "$run" || true
    grep '^S[0-9]' "$run" >"$OUT/c_steps_$precision.txt" || true
    steps=$(wc -l <"$OUT/models/expected_$precision.txt")
    if ! grep -q "^MODEL $want_precision " "$run"; then
        bad "C firmware ($precision): did not run the $want_precision model"
    elif cmp -s "$OUT/c_steps_$precision.txt" "$OUT/models/expected_$precision.txt"; then
        ok "C firmware ($precision): $steps steps × (62 outputs + 4 latents) bit-identical to host rom-infer"
    else
        bad "C firmware ($precision): QEMU output differs from host rom-infer:"
        diff "$OUT/c_steps_$precision.txt" "$OUT/models/expected_$precision.txt" | head -n 6 | cut -c1-160
    fi
    # The staticlib brings a panic handler; with LTO it becomes core::panicking::panic_fmt, which
    # the linker keeps only if some code path can reach it.
    panics=$(arm-none-eabi-nm -C "$elf" | grep -E 'core::panicking|slice_index_fail|panic_bounds' || true)
    if [ -n "$panics" ]; then
        bad "C firmware ($precision): a path to the panic handler is linked:"
        echo "$panics"
    else
        ok "C firmware ($precision): no path to the panic handler linked"
    fi
    insn[c_$precision]=$(sed -n 's/.* \([0-9]*\) instructions\/step.*/\1/p' "$run")
    read -r f r _ <<<"$(footprint "$elf")"
    flash[c_$precision]=$f
    ram[c_$precision]=$r
    stack_step[c_$precision]=$(field "$run" "STACK step" "bytes")
    stack_all[c_$precision]=$(field "$run" "high-water" "bytes")

    step "Rust firmware ($precision), the reference: build and run under QEMU"
    features=()
    [ "$precision" = int8 ] && features=(--features int8)
    (cd "$FW" && cargo build --quiet --locked --release --target-dir "$FW/target" "${features[@]}")
    rust_elf="$OUT/rust_firmware_$precision.elf"
    cp "$FW/target/$TARGET/release/rom-infer-firmware" "$rust_elf"
    rust_run="$OUT/rust_qemu_$precision.txt"
    timeout 120 qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic \
        -semihosting-config enable=on,target=native -icount shift=0 -kernel "$rust_elf" >"$rust_run" || true
    grep -v '^S[0-9]' "$rust_run" || true
    if grep '^S[0-9]' "$rust_run" | cmp -s - "$OUT/c_steps_$precision.txt"; then
        ok "Rust and C firmware ($precision): identical output bits"
    else
        bad "Rust and C firmware ($precision): output bits differ"
    fi
    insn[rust_$precision]=$(sed -n 's/.* \([0-9]*\) instructions\/step.*/\1/p' "$rust_run")
    read -r f r _ <<<"$(footprint "$rust_elf")"
    flash[rust_$precision]=$f
    ram[rust_$precision]=$r
    stack_step[rust_$precision]=$(field "$rust_run" "STACK step" "bytes")
    stack_all[rust_$precision]=$(field "$rust_run" "high-water" "bytes")

    c=${insn[c_$precision]:-0}
    r=${insn[rust_$precision]:-0}
    if [ "$r" -gt 0 ] && [ "$c" -gt 0 ] && [ $((c * 100)) -le $((r * 102)) ]; then
        ok "C firmware ($precision): $c instructions per step, Rust firmware $r (within 2 %)"
    else
        bad "C firmware ($precision): $c instructions per step, Rust firmware $r (target: within 2 %)"
    fi
done

step "C API against the Rust firmware (QEMU mps2-an386, Cortex-M4F; bytes)"
printf '%-14s %12s %12s %9s %9s %12s %12s\n' "" "insn/step" "C/Rust" "flash" "RAM" "stack step" "stack total"
for precision in f32 int8; do
    for who in rust c; do
        k="${who}_$precision"
        ratio=""
        if [ "$who" = c ]; then
            ratio=$(awk -v c="${insn[$k]:-0}" -v r="${insn[rust_$precision]:-1}" 'BEGIN { printf "%+.2f %%", (c / r - 1) * 100 }')
        fi
        printf '%-14s %12s %12s %9s %9s %12s %12s\n' "$who $precision" "${insn[$k]:-?}" "$ratio" \
            "${flash[$k]:-?}" "${ram[$k]:-?}" "${stack_step[$k]:-?}" "${stack_all[$k]:-?}"
    done
done
echo "flash: vector table + text + rodata (model file and forcing included) + .data image;"
echo "RAM: .data + .bss (the C firmware keeps model and state there, the Rust one on its stack)."

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
