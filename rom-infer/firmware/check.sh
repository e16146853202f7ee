#!/usr/bin/env bash
# Builds the firmware for the f32, int8, fixed16 and fixed8 study models, runs each under QEMU
# (mps2-an386, Cortex-M4F) and the f32 and fixed-point ones also on a Cortex-M0 (QEMU microbit,
# nRF51, no FPU), and checks that every output bit equals host rom-infer's for the same model and
# forcing; fails if the Cortex-M4F step code of the fixed16 build has no SMLAD or if the
# fixed-point study model needs more than 2 KB of RAM (state + step stack); prints the
# footprint and speed figures quoted in rom-infer/README.md. Also checks that the Python writer in
# rom-infer/FORMAT.md reproduces rom-infer's files (when python3 exists).
#
# Usage: rom-infer/firmware/check.sh   (from anywhere; non-interactive, installs what it needs)
# Exit status: 0 when every run matches bit for bit, SMLAD is there and the RAM fits, non-zero
# otherwise.
set -euo pipefail
FW="$(cd "$(dirname "$0")" && pwd)"
ROOT="$(cd "$FW/../.." && pwd)"
MODELS="$FW/models"
OUT="$FW/target/check"

step() { printf '\n==> %s\n' "$*"; }

step "toolchain: Cortex-M4F and Cortex-M0 targets, llvm-tools (llvm-size, llvm-objdump)"
rustup target add thumbv7em-none-eabihf thumbv6m-none-eabi
rustup component add llvm-tools >/dev/null 2>&1 || true
LLVM_SIZE="$(find "$(rustc --print sysroot)" -name llvm-size -type f | head -n 1)"
LLVM_OBJDUMP="$(find "$(rustc --print sysroot)" -name llvm-objdump -type f | head -n 1)"

if ! command -v qemu-system-arm >/dev/null 2>&1; then
    step "installing qemu-system-arm"
    export DEBIAN_FRONTEND=noninteractive
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get update -qq
    $SUDO apt-get install -y -qq qemu-system-arm >/dev/null
fi

step "host: seeded random study model (f32, int8, fixed16, fixed8), forcing, expected outputs"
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
        "$MODELS/study_f32.postcard" "$MODELS/study_int8.postcard" \
        "$MODELS/study_fixed16.postcard" "$MODELS/study_fixed8.postcard" \
        "$MODELS/study_play8_f32.postcard" "$MODELS/study_play8_fixed16.postcard" \
        "$MODELS/study_mix8_f32.postcard" "$MODELS/study_mix8_fixed16.postcard" \
        "$MODELS/study_mix8_fixed8.postcard" "$MODELS/study_inertia8_f32.postcard" \
        "$MODELS/study_inertia8_fixed16.postcard"; then
        passed=$((passed + 1))
    else
        failed=$((failed + 1))
        status=1
    fi
else
    echo "python3 not installed: FORMAT.md writer check skipped"
fi
# run TARGET MACHINE PRECISION [play8]: build, run under QEMU, compare with the host's bits
# (with play8: the model with 8 play operators per channel and an envelope, whose step lines
# also carry the envelope flag).
run() {
    local target=$1 machine=$2 precision=$3 variant=${4:-} features=() qemu_cpu=()
    local list=""
    [ "$precision" != f32 ] && list="$precision"
    [ -n "$variant" ] && list="${list:+$list,}$variant"
    [ -n "$list" ] && features=(--features "$list")
    [ "$machine" = mps2-an386 ] && qemu_cpu=(-cpu cortex-m4)
    local name="${variant:+${variant}_}$precision"
    local tag="$precision${variant:+ $variant} on $machine"
    step "firmware ($tag): build"
    (cd "$FW" && cargo build --quiet --locked --release --target-dir "$FW/target" \
        --target "$target" "${features[@]}")
    elf="$OUT/firmware_${machine}_$name.elf"
    cp "$FW/target/$target/release/rom-infer-firmware" "$elf"

    step "firmware ($tag): run under QEMU (-icount shift=0)"
    local log="$OUT/qemu_${machine}_$name.txt"
    timeout 600 qemu-system-arm -machine "$machine" "${qemu_cpu[@]}" -nographic \
        -semihosting-config enable=on,target=native -icount shift=0 -kernel "$elf" >"$log" || true
    grep -v '^S[0-9]' "$log" || true
    local want_precision
    case "$precision" in
        f32) want_precision=F32 ;; int8) want_precision=Int8 ;;
        fixed16) want_precision=Fixed16 ;; fixed8) want_precision=Fixed8 ;;
    esac
    if ! grep -q "^MODEL $want_precision " "$log"; then
        echo "FAIL ($tag): the image does not run the $want_precision model"
        status=1
        failed=$((failed + 1))
        return
    fi
    grep '^S[0-9]' "$log" >"$OUT/steps_${machine}_$name.txt" || true
    local steps
    steps=$(wc -l <"$MODELS/expected_$name.txt")
    if cmp -s "$OUT/steps_${machine}_$name.txt" "$MODELS/expected_$name.txt"; then
        echo "OK ($tag): $steps steps × (62 outputs + 4 latents${variant:+ + envelope flag}) bit-identical to host rom-infer"
        passed=$((passed + 1))
    else
        echo "FAIL ($tag): QEMU output differs from host rom-infer:"
        diff "$OUT/steps_${machine}_$name.txt" "$MODELS/expected_$name.txt" | head -n 6 | cut -c1-160
        status=1
        failed=$((failed + 1))
    fi
    if [ -n "$LLVM_SIZE" ]; then
        echo "footprint ($tag), bytes:"
        "$LLVM_SIZE" -A "$elf" | awk '$1 ~ /^\.(vector_table|text|rodata|data|bss|uninit)$/ {print "  " $1, $2}'
    else
        echo "footprint ($tag): llvm-size not available (rustup component llvm-tools)"
    fi
}

for precision in f32 int8 fixed16 fixed8; do
    run thumbv7em-none-eabihf mps2-an386 "$precision"
done
for precision in f32 fixed16 fixed8; do
    run thumbv7em-none-eabihf mps2-an386 "$precision" play8
done
# The same play model with a play mix (format version 5: 32 operators on their own
# combinations of the loads), in every precision.
for precision in f32 int8 fixed16 fixed8; do
    run thumbv7em-none-eabihf mps2-an386 "$precision" mix8
done
# The mixed play model with an inertia correction of the output (format version 6: 62 × 4 f32
# weights on the second difference of the scaled forcing), f32 and fixed16.
for precision in f32 fixed16; do
    run thumbv7em-none-eabihf mps2-an386 "$precision" inertia8
done

step "Cortex-M4F fixed16: the step's code uses SMLAD (two 16-bit multiply-accumulates)"
# The step is `rom_step` → `Model::step`, whose fixed-point matrix products are the kernel
# functions of `rom_infer::fixed::kernel`; count SMLAD over those symbols.
if [ -z "$LLVM_OBJDUMP" ]; then
    echo "FAIL: llvm-objdump not available (rustup component llvm-tools)"
    status=1
    failed=$((failed + 1))
else
    n_smlad=$("$LLVM_OBJDUMP" -d --no-show-raw-insn "$OUT/firmware_mps2-an386_fixed16.elf" | awk '
        /^[0-9a-f]+ <.*>:$/ { inside = ($0 ~ /rom_step|5model.*4step|5fixed6kernel/) }
        inside && $2 == "smlad" { n++ }
        END { print n + 0 }')
    if [ "$n_smlad" -gt 0 ]; then
        echo "OK: $n_smlad SMLAD instructions in the step's code"
        passed=$((passed + 1))
    else
        echo "FAIL: no SMLAD in the step's code (the compiler no longer pairs the 16-bit MACs)"
        status=1
        failed=$((failed + 1))
    fi
fi

for precision in f32 fixed16 fixed8; do
    run thumbv6m-none-eabi microbit "$precision"
done
# The play model without and with its mix in fixed16 on the Cortex-M0, the chip without an FPU
# that needs the fixed-point files: the mix's cost per step beside the unmixed model's.
# With the inertia correction too: on the Cortex-M0 its f32 stage runs in soft float.
for variant in play8 mix8 inertia8; do
    run thumbv6m-none-eabi microbit fixed16 "$variant"
done

# ram MACHINE PRECISION: the study model's RAM, state plus the step's stack (what the firmware
# reports as `SIZE State` and `STACK step`), against the 2 KB budget of a small sensor node.
RAM_LIMIT=2048
ram() {
    local log="$OUT/qemu_$1_$2.txt" state stack
    state=$(sed -n 's/^SIZE State \([0-9]*\) bytes.*/\1/p' "$log")
    stack=$(sed -n 's/^STACK step \([0-9]*\) bytes.*/\1/p' "$log")
    if [ -z "$state" ] || [ -z "$stack" ]; then
        echo "FAIL (RAM, $2 on $1): no SIZE/STACK lines in $log"
        status=1
        failed=$((failed + 1))
    elif [ $((state + stack)) -le "$RAM_LIMIT" ]; then
        echo "OK (RAM, $2 on $1): state $state + step stack $stack = $((state + stack)) bytes <= $RAM_LIMIT"
        passed=$((passed + 1))
    else
        echo "FAIL (RAM, $2 on $1): state $state + step stack $stack = $((state + stack)) bytes > $RAM_LIMIT"
        status=1
        failed=$((failed + 1))
    fi
}
step "RAM: state + step stack of the fixed-point study model within $RAM_LIMIT bytes"
for machine in mps2-an386 microbit; do
    for precision in fixed16 fixed8; do
        ram "$machine" "$precision"
    done
done
m0_per_step() { sed -n 's/.* \([0-9]*\) instructions\/step.*/\1/p' "$OUT/qemu_microbit_$1.txt"; }
f32_m0=$(m0_per_step f32)
for precision in fixed16 fixed8; do
    q_m0=$(m0_per_step "$precision")
    if [ -n "$f32_m0" ] && [ -n "$q_m0" ] && [ "$q_m0" -gt 0 ]; then
        echo "Cortex-M0: f32 (soft float) $f32_m0, $precision $q_m0 instructions/step: $((f32_m0 / q_m0))× fewer"
    fi
done

# per_step MACHINE NAME: instructions per step of a run (its `INSN` line).
per_step() { sed -n 's/.* \([0-9]*\) instructions\/step.*/\1/p' "$OUT/qemu_$1_$2.txt"; }
for machine in mps2-an386 microbit; do
    plain=$(per_step "$machine" play8_fixed16)
    mixed=$(per_step "$machine" mix8_fixed16)
    if [ -n "$plain" ] && [ -n "$mixed" ]; then
        echo "$machine fixed16 play model: $plain instructions/step without the mix, $mixed with it ($((mixed - plain)) more)"
    fi
done
# inertia_cost MACHINE PRECISION: the mixed play model's instructions per step without and
# with the inertia correction.
inertia_cost() {
    local without with
    without=$(per_step "$1" "mix8_$2")
    with=$(per_step "$1" "inertia8_$2")
    if [ -n "$without" ] && [ -n "$with" ]; then
        echo "$1 $2 mixed play model: $without instructions/step without the inertia correction, $with with it ($((with - without)) more)"
    fi
}
inertia_cost mps2-an386 f32
inertia_cost mps2-an386 fixed16
inertia_cost microbit fixed16

echo "$passed passed, $failed failed"
exit "$status"
