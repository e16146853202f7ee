"""Checks rom-infer/FORMAT.md against rom-infer: reads the f32 model file written by
`examples/make_model.rs` with an independent reader that follows FORMAT.md's field table, then
runs the Python writer printed in FORMAT.md on the decoded contents and requires it to reproduce
both the f32 and the int8 file byte for byte. Fixed-point files given after them are read with
the same reader following FORMAT.md's fixed-point section, and their row exponents and
accumulator bound are checked.

Usage: python3 format_check.py FORMAT.md study_f32.postcard study_int8.postcard [FIXED...]
"""
import re
import struct
import sys
import zlib


def writer_from(format_md):
    """Executes the ```python block of FORMAT.md and returns its namespace."""
    text = open(format_md, encoding="utf-8").read()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    if len(blocks) != 1:
        sys.exit("FORMAT.md must contain exactly one python block, found %d" % len(blocks))
    namespace = {}
    exec(compile(blocks[0], "FORMAT.md", "exec"), namespace)
    return namespace


def read(path):
    b = open(path, "rb").read()
    if b[:4] != b"SSIR":
        sys.exit("%s: bad magic" % path)
    if zlib.crc32(b[:-4]) != struct.unpack("<I", b[-4:])[0]:
        sys.exit("%s: bad CRC" % path)
    pos = 4

    def varint():
        nonlocal pos
        n = shift = 0
        while True:
            c = b[pos]
            pos += 1
            n |= (c & 0x7F) << shift
            shift += 7
            if c < 0x80:
                return n

    def blob():
        nonlocal pos
        p = varint()
        pos += p
        n = varint()
        if pos % 4:
            sys.exit("%s: blob at offset %d is not 4-byte aligned" % (path, pos))
        d = b[pos:pos + n]
        pos += n
        return d

    def floats(d):
        return list(struct.unpack("<%df" % (len(d) // 4), d))

    version, precision = varint(), varint()
    if version not in (4, 5, 6) or precision not in (0, 2, 3):
        sys.exit("%s: expected version 4, 5 or 6, precision f32 or fixed point" % path)
    dims = [varint() for _ in range(5)]
    if [varint(), varint()] != [1, 0]:
        sys.exit("%s: activations are not tanh, identity" % path)
    dt = struct.unpack("<f", b[pos:pos + 4])[0]
    pos += 4
    n = varint()
    names = b[pos:pos + n].decode("ascii").split("\n")
    pos += n
    m = {"dims": dims, "dt_s": dt, "dof_names": names}
    for v in ("forcing_offset", "forcing_scale", "latent_offset", "latent_scale",
              "output_offset", "output_scale", "z_init"):
        m[v] = floats(blob())
    f, l, h, d, _ = dims

    def ints(d, width):
        fmt = {1: "b", 2: "h", 4: "i"}[width]
        return list(struct.unpack("<%d%s" % (len(d) // width, fmt), d))

    def matrix(cols):
        raw, scales = blob(), blob()
        if precision == 0:
            values = floats(raw)
            if scales:
                sys.exit("%s: f32 matrix with row scales" % path)
            exps = []
        else:
            values = ints(raw, 1 if precision == 3 else 2)
            exps = ints(scales, 1)
        return [values[i:i + cols] for i in range(0, len(values), cols)], exps

    bias = (lambda d: floats(d)) if precision == 0 else (lambda d: ints(d, 4))
    # w_ih's width depends on the play count, which follows the layers (field 26a): read it
    # one column wide and reshape below.
    (w_ih, m["e_gate"]), (m["w_hh"], e_hh), m["b"] = matrix(1), matrix(h), bias(blob())
    (m["w_head"], m["e_head"]), m["b_head"] = matrix(h), bias(blob())
    (m["w_dec1"], m["e_dec1"]), m["b_dec1"] = matrix(l), bias(blob())
    (m["w_dec2"], m["e_dec2"]), m["b_dec2"] = matrix(d), bias(blob())
    m["forcing_gain"], m["output_gain"] = floats(blob()), floats(blob())
    p = varint()
    thresholds, rest = blob(), blob()
    values = floats if precision == 0 else (lambda d: ints(d, 4))
    if p:
        t = values(thresholds)
        m["play"] = {"thresholds": [t[c * p:(c + 1) * p] for c in range(f)], "rest": values(rest)}
    elif thresholds or rest:
        sys.exit("%s: play values without a play count" % path)
    if varint():
        limit = struct.unpack("<f", b[pos:pos + 4])[0]
        pos += 4
        mean, inv, lo, hi = (floats(blob()) for _ in range(4))
        m["envelope"] = {"limit": limit, "mean": mean, "min": lo, "max": hi,
                         "inv_cov": [inv[i * f:(i + 1) * f] for i in range(f)]}
    # Field 26d, the latent skip: T, T x 3 u16 factor slots, the [L][T] weight matrix.
    t = varint()
    slots = blob()
    if t:
        slots = struct.unpack("<%dH" % (3 * t), slots)
        raw, e_raw = blob(), blob()
        # f32 in f32 files; i32 with one i8 exponent per row in fixed-point files.
        flat = floats(raw) if precision == 0 else ints(raw, 4)
        w_skip, e_skip = [flat[i:i + t] for i in range(0, len(flat), t)], ints(e_raw, 1)
    elif blob() or blob():
        sys.exit("%s: skip weights without a term count" % path)
    if t:
        factors = [[q for q in slots[3 * i:3 * i + 3] if q != 0xFFFF] for i in range(t)]
        if any(q >= f * (1 + p) for fs in factors for q in fs):
            sys.exit("%s: latent skip factor index outside the forcing input" % path)
        if (precision == 0) == bool(e_skip) or not all(-31 <= e <= 0 for e in e_skip):
            sys.exit("%s: skip row exponents absent in fixed point, present in f32, or outside -31..0" % path)
        m["skip"] = {"factors": factors, "w": w_skip}
    elif slots:
        sys.exit("%s: skip factors without a term count" % path)
    # Field 26e (version 5), the play mix: F*P rows of F weights, or empty; f32 in f32 (and
    # int8) files, Q15 i32 in fixed point, each |m| <= 2^15 and each row's sum |m| * 2^15
    # within the i32 accumulator.
    raw_mix = blob() if version >= 5 else b""
    mix = (floats(raw_mix) if precision == 0 else ints(raw_mix, 4)) if raw_mix else []
    if mix:
        if not p or len(mix) != f * p * f:
            sys.exit("%s: a play mix without play operators or of the wrong length" % path)
        rows = [mix[o * f:(o + 1) * f] for o in range(f * p)]
        if precision != 0:
            if any(abs(q) > 2**15 for row in rows for q in row):
                sys.exit("%s: a fixed-point mix weight outside +-2^15" % path)
            if any(sum(abs(q) for q in row) * 32768 > 2**31 - 1 for row in rows):
                sys.exit("%s: a fixed-point mix row can overflow its accumulator" % path)
            print("%s: fixed-point play mix, %d operators, sum |m| per row %d..%d (2^15 = 32768)" % (
                path.split("/")[-1], len(rows), min(sum(abs(q) for q in r) for r in rows),
                max(sum(abs(q) for q in r) for r in rows)))
        m["play"]["mix"] = rows
    # Field 26f (version 6), the inertia correction: O rows of F finite f32, or empty; f32 in
    # every precision.
    raw_inertia = blob() if version >= 6 else b""
    if raw_inertia:
        inertia = floats(raw_inertia)
        o = dims[4]
        if len(inertia) != o * f or not all(abs(v) < float("inf") for v in inertia):
            sys.exit("%s: inertia weights of the wrong length or not finite" % path)
        m["inertia"] = [inertia[r * f:(r + 1) * f] for r in range(o)]
        print("%s: inertia correction, %d x %d f32 weights" % (path.split("/")[-1], o, f))
    cols = f * (1 + p) + l
    flat = [v for row in w_ih for v in row]
    m["w_ih"] = [flat[i:i + cols] for i in range(0, len(flat), cols)]
    if precision != 0:
        # w_hh's own exponents (empty: shared), each no coarser than its row's e_gate.
        e_hh = e_hh or list(m["e_gate"])
        if len(e_hh) != len(m["e_gate"]) or any(not -31 <= a <= b for a, b in zip(e_hh, m["e_gate"])):
            sys.exit("%s: w_hh exponents not one per gate row in -31..e_gate" % path)
        m["e_hh"] = e_hh
        ranges = {"e_gate": (-31, -1), "e_head": (-31, 0), "e_dec1": (-31, -1)}
        for key, (lo, hi) in ranges.items():
            if not all(lo <= e <= hi for e in m[key]):
                sys.exit("%s: %s outside %d..%d" % (path, key, lo, hi))
        # Gate rows: (sum |q_ih| * 2^15 + |b|) * 2^(e_gate - e_hh) + sum |q_hh| * 2^15.
        for r, (qi, qh, bq, e, eh) in enumerate(zip(m["w_ih"], m["w_hh"], m["b"], m["e_gate"], e_hh)):
            worst = (sum(abs(q) for q in qi) * 32768 + abs(bq)) * 2 ** (e - eh) \
                + sum(abs(q) for q in qh) * 32768
            if worst > 2**31 - 1:
                sys.exit("%s: gate row %d can overflow its accumulator (%d)" % (path, r, worst))
        finer = sum(1 for a, b in zip(e_hh, m["e_gate"]) if a < b)
        print("%s: %d of %d gate rows with a finer w_hh exponent" % (path.split("/")[-1], finer, len(e_hh)))
        layers = [("w_head", m["w_head"], m["b_head"]), ("w_dec1", m["w_dec1"], m["b_dec1"]),
                  ("w_dec2", m["w_dec2"], m["b_dec2"])]
        for name, rows, biases in layers:
            worst = max(sum(abs(q) for q in row) * 32768 + abs(bq) for row, bq in zip(rows, biases))
            if worst > 2**31 - 1:
                sys.exit("%s: %s can overflow its accumulator (%d)" % (path, name, worst))
        if len(m["forcing_gain"]) != f or len(m["output_gain"]) != dims[4]:
            sys.exit("%s: gains of the wrong length" % path)
    elif m["forcing_gain"] or m["output_gain"]:
        sys.exit("%s: f32 file with fixed-point gains" % path)
    if pos != len(b) - 4:
        sys.exit("%s: %d bytes between the last blob and the CRC" % (path, len(b) - 4 - pos))
    return b, m


def main():
    format_md, f32_path, int8_path = sys.argv[1:4]
    w = writer_from(format_md)
    ok = True
    for path in sys.argv[4:]:
        if path.endswith("_f32.postcard"):
            # An f32 file with play operators and an envelope: the writer reproduces it too.
            want, model = read(path)
            same = w["write_model"](model, w["F32"]) == want
            ok &= same
            print("%s: FORMAT.md writer %s (%d bytes, %d play operators per channel, envelope %s, "
                  "%d skip terms, play mix %s, inertia %s)" % (
                path.split("/")[-1], "reproduces rom-infer byte for byte" if same else "DIFFERS",
                len(want), len(model.get("play", {"thresholds": [[]]})["thresholds"][0]),
                "yes" if "envelope" in model else "no", len(model.get("skip", {"factors": []})["factors"]),
                "yes" if "mix" in model.get("play", {}) else "no",
                "yes" if "inertia" in model else "no"))
            continue
        _, fixed = read(path)
        worst = max(max(abs(q) for q in row) for row in fixed["w_hh"])
        print("%s: fixed-point layout as FORMAT.md says, every row within the accumulator "
              "bound (largest |q| in w_hh: %d)" % (path.split("/")[-1], worst))
    f32_bytes, model = read(f32_path)
    for precision, path, want in ((w["F32"], f32_path, f32_bytes),
                                  (w["INT8"], int8_path, open(int8_path, "rb").read())):
        got = w["write_model"](model, precision)
        same = got == want
        ok &= same
        print("%s: FORMAT.md writer %s (%d bytes)" % (
            path.split("/")[-1], "reproduces rom-infer byte for byte" if same else "DIFFERS", len(want)))
    sys.exit(0 if ok else 1)


main()
