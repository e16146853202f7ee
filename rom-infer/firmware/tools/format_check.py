"""Checks rom-infer/FORMAT.md against rom-infer: reads the f32 model file written by
`examples/make_model.rs` with an independent reader that follows FORMAT.md's field table, then
runs the Python writer printed in FORMAT.md on the decoded contents and requires it to reproduce
both the f32 and the int8 file byte for byte.

Usage: python3 format_check.py FORMAT.md study_f32.postcard study_int8.postcard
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
    if (version, precision) != (1, 0):
        sys.exit("%s: expected version 1, f32" % path)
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

    def matrix(cols):
        values = floats(blob())
        if blob():
            sys.exit("%s: f32 matrix with row scales" % path)
        return [values[i:i + cols] for i in range(0, len(values), cols)]

    m["w_ih"], m["w_hh"], m["b"] = matrix(f + l), matrix(h), floats(blob())
    m["w_head"], m["b_head"] = matrix(h), floats(blob())
    m["w_dec1"], m["b_dec1"] = matrix(l), floats(blob())
    m["w_dec2"], m["b_dec2"] = matrix(d), floats(blob())
    if pos != len(b) - 4:
        sys.exit("%s: %d bytes between the last blob and the CRC" % (path, len(b) - 4 - pos))
    return b, m


def main():
    format_md, f32_path, int8_path = sys.argv[1:4]
    w = writer_from(format_md)
    f32_bytes, model = read(f32_path)
    ok = True
    for precision, path, want in ((w["F32"], f32_path, f32_bytes),
                                  (w["INT8"], int8_path, open(int8_path, "rb").read())):
        got = w["write_model"](model, precision)
        same = got == want
        ok &= same
        print("%s: FORMAT.md writer %s (%d bytes)" % (
            path.split("/")[-1], "reproduces rom-infer byte for byte" if same else "DIFFERS", len(want)))
    sys.exit(0 if ok else 1)


main()
