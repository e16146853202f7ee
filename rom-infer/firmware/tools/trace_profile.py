#!/usr/bin/env python3
"""Instructions per ROM step, per function (and optionally per address), from a QEMU trace.

Counts every instruction executed between an entry of `rom_step` and the firmware's return to
its main function: each executed translation block adds its instructions once, so the sums are
exact executed-instruction counts, divided by the number of `rom_step` calls (per step).

    qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic \
        -semihosting-config enable=on,target=native -icount shift=0 \
        -kernel rom-infer/firmware/target/check/firmware_mps2-an386_fixed16.elf \
        -d in_asm,exec,nochain -D trace.log > /dev/null
    python3 rom-infer/firmware/tools/trace_profile.py trace.log \
        rom-infer/firmware/target/check/firmware_mps2-an386_fixed16.elf [FUNCTION]

The firmware's stack measurement calls `rom_step` once from `stack_used_by`, whose own
instructions therefore appear too (about 240 per step, not part of the step).
With FUNCTION (a substring of a symbol name) it also lists that function's instructions with
their executions per step. Needs llvm-nm (rustup component llvm-tools).
"""
import bisect
import collections
import glob
import re
import subprocess
import sys


def symbols(elf):
    sysroot = subprocess.check_output(["rustc", "--print", "sysroot"], text=True).strip()
    nm = glob.glob(sysroot + "/**/llvm-nm", recursive=True)[0]
    out = subprocess.check_output([nm, "-n", "-C", "--defined-only", elf], text=True)
    syms = []
    for line in out.splitlines():
        parts = line.split(" ", 2)
        if len(parts) == 3 and parts[1] in "tT":
            syms.append((int(parts[0], 16) & ~1, parts[2]))
    return sorted(syms)


def main():
    trace, elf = sys.argv[1], sys.argv[2]
    detail = sys.argv[3] if len(sys.argv) > 3 else None
    syms = symbols(elf)
    starts = [a for a, _ in syms]

    def name(pc):
        i = bisect.bisect_right(starts, pc) - 1
        return syms[i][1] if i >= 0 else "?"

    entry = next(a for a, n in syms if n == "rom_step")
    main_i = next(i for i, (_, n) in enumerate(syms) if "__cortex_m_rt_main" in n)
    main_lo, main_hi = syms[main_i][0], syms[main_i + 1][0]

    insn = re.compile(r"^0x([0-9a-f]+):\s+[0-9a-f]{4}(?: [0-9a-f]{4})?\s+(.*)$")
    exec_line = re.compile(r"^Trace \d+: (0x[0-9a-f]+) \[([0-9a-f/]+)\]")
    blocks, text, counts = {}, {}, collections.Counter()
    pending, inside = None, False
    with open(trace) as f:
        for line in f:
            if line.startswith("Trace"):
                m = exec_line.match(line)
                key = m.group(1) + m.group(2)
                if pending is not None:
                    blocks[key], pending = pending, None
                block = blocks.get(key, ())
                if block:
                    if block[0] == entry:
                        inside = True
                    elif main_lo <= block[0] < main_hi:
                        inside = False
                if inside:
                    for a in block:
                        counts[a] += 1
            elif line.startswith("IN:"):
                pending = []
            elif pending is not None:
                m = insn.match(line)
                if m:
                    a = int(m.group(1), 16)
                    pending.append(a)
                    text[a] = m.group(2).strip()

    steps = counts[entry]
    per_fn = collections.Counter()
    for a, c in counts.items():
        per_fn[name(a)] += c
    print(f"{steps} rom_step calls; instructions per step:")
    for fn, c in per_fn.most_common():
        print(f"{c / steps:10.1f}  {fn}")
    print(f"{sum(per_fn.values()) / steps:10.1f}  total")
    if detail:
        for a in sorted(a for a in counts if detail in name(a)):
            print(f"{a:08x} {counts[a] / steps:9.1f}  {text.get(a, '')}")


if __name__ == "__main__":
    main()
