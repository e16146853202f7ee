#!/usr/bin/env bash
# Builds the firmware for the f32 and the int8 study model, runs both under QEMU (mps2-an386,
# Cortex-M4F) and checks that every output bit equals host rom-infer's for the same model and
# forcing; prints the footprint and speed figures quoted in rom-infer/README.md. Also checks that
# the Python writer in rom-infer/FORMAT.md reproduces rom-infer's files (when python3 exists).
#
# Usage: rom-infer/firmware/check.sh   (from anywhere; non-interactive, installs what it needs)
# Exit status: 0 when both precisions match bit for bit, non-zero otherwise.
set -euo pipefail
FW="$(cd "$(dirname "$0")" && pwd)"
ROOT="$(cd "$FW/../.." && pwd)"
MODELS="$FW/models"
OUT="$FW/target/check"

step() { printf '\n==> %s\n' "$*"; }

step "toolchain: thumbv7em-none-eabihf target, llvm-tools (llvm-size, for the footprint only)"
rustup target add thumbv7em-none-eabihf
rustup component add llvm-tools >/dev/null 2>&1 || true
LLVM_SIZE="$(find "$(rustc --print sysroot)" -name llvm-size -type f | head -n 1)"

if ! command -v qemu-system-arm >/dev/null 2>&1; then
    step "installing qemu-system-arm"
    export DEBIAN_FRONTEND=noninteractive
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get update -qq
    $SUDO apt-get install -y -qq qemu-system-arm >/dev/null
fi

step "host: seeded random study model (f32 + int8), forcing, expected outputs"
# Dev profile: reuses the test build of the workspace, and doubles as a check that the host
# outputs do not depend on the optimisation level.
(cd "$ROOT" && cargo run --quiet -p rom-infer --features std --example make_model -- "$MODELS")

mkdir -p "$OUT"
status=0
passed=0
failed=0

step "FORMAT.md: its Python writer reproduces both files byte for byte"
if command -v python3 >/dev/null 2>&1; then
    if python3 "$FW/tools/format_check.py" "$FW/../FORMAT.md" \
        "$MODELS/study_f32.postcard" "$MODELS/study_int8.postcard"; then
        passed=$((passed + 1))
    else
        failed=$((failed + 1))
        status=1
    fi
else
    echo "python3 not installed: FORMAT.md writer check skipped"
fi
for precision in f32 int8; do
    features=()
    [ "$precision" = int8 ] && features=(--features int8)
    step "firmware ($precision): build"
    (cd "$FW" && cargo build --quiet --locked --release --target-dir "$FW/target" "${features[@]}")
    elf="$OUT/firmware_$precision.elf"
    cp "$FW/target/thumbv7em-none-eabihf/release/rom-infer-firmware" "$elf"

    step "firmware ($precision): run under QEMU (-icount shift=0)"
    timeout 120 qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic \
        -semihosting-config enable=on,target=native -icount shift=0 -kernel "$elf" \
        >"$OUT/qemu_$precision.txt"
    grep -v '^S[0-9]' "$OUT/qemu_$precision.txt" || true
    want_precision=$([ "$precision" = int8 ] && echo Int8 || echo F32)
    if ! grep -q "^MODEL $want_precision " "$OUT/qemu_$precision.txt"; then
        echo "FAIL ($precision): the image does not run the $want_precision model"
        status=1
        failed=$((failed + 1))
        continue
    fi
    grep '^S[0-9]' "$OUT/qemu_$precision.txt" >"$OUT/steps_$precision.txt" || true
    steps=$(wc -l <"$MODELS/expected_$precision.txt")
    if cmp -s "$OUT/steps_$precision.txt" "$MODELS/expected_$precision.txt"; then
        echo "OK ($precision): $steps steps × (62 outputs + 4 latents) bit-identical to host rom-infer"
        passed=$((passed + 1))
    else
        echo "FAIL ($precision): QEMU output differs from host rom-infer:"
        diff "$OUT/steps_$precision.txt" "$MODELS/expected_$precision.txt" | head -n 6 | cut -c1-160
        status=1
        failed=$((failed + 1))
    fi
    if [ -n "$LLVM_SIZE" ]; then
        echo "footprint ($precision), bytes:"
        "$LLVM_SIZE" -A "$elf" | awk '$1 ~ /^\.(vector_table|text|rodata|data|bss|uninit)$/ {print "  " $1, $2}'
    else
        echo "footprint ($precision): llvm-size not available (rustup component llvm-tools)"
    fi
done

echo "$passed passed, $failed failed"
exit "$status"
