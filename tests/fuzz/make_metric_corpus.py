#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""make_metric_corpus.py -- regenerate tests/fuzz/corpus/metric/ (the seed corpus
of the metric-file loader) with the mdpm tool.

    python3 tests/fuzz/make_metric_corpus.py build/tools/mdpm

Valid files are compiled from small models (every precision, with and without
names, the one-state header-only file); the evil files are those of
tests/test_format.c (test_evil_files) and a few more, each made from a valid
file by one edit with the checksum recomputed (except where the checksum is
the point).  File names say what the loader must answer: ok-* is accepted,
errN-* fails with error code -N (see fuzz_expect() in fuzz_common.h); some
of them are regression tests of findings (tests/fuzz/README.md).  Output is
deterministic: running it twice gives the same bytes.  Needs only the Python
standard library.
"""
import math
import os
import struct
import subprocess
import sys
import tempfile
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
OUT = os.path.join(HERE, "corpus", "metric")

CORRIDOR = """states: 3
actions: stay right
T: stay identity
T: right : 0 : 1 0.8
T: right : 0 : 0 0.2
T: right : 1
0 0.2 0.8
T: right : 2 : 2 1.0
R: right : * : 2 1.0
"""
ONE = "states: only\nactions: wait\nT: wait identity\n"
# 4 states x 4 actions: N = 16, so the pair triangle (120 u8 values) ends the
# file without padding when names are left out.
SIXTEEN = "states: 4\nactions: 4\nT: * uniform\nT: 0 : 0 : 0 0.4\nT: 0 : 0 : 1 0.1\n"


def compile_model(mdpm, text, prec, *extra):
    with tempfile.TemporaryDirectory() as t:
        src, dst = os.path.join(t, "m.mdp"), os.path.join(t, "m.mdpm")
        with open(src, "w") as f:
            f.write(text)
        if "--learner" not in extra:  # the files of format 1.0/1.1 unless asked
            extra = extra + ("--learner", "paper")
        subprocess.run([mdpm, "compile", src, "-o", dst, "--precision", prec, "--quiet",
                        "--threads", "1", *extra], check=True)
        with open(dst, "rb") as f:
            return bytearray(f.read())


def strip_goals(b):
    """A format 1.3 file without its goal table: the 1.2 file."""
    lo = u32(b, sec(10, 8))
    if not u32(b, lo + 28):
        return b
    end = lo + (u32(b, sec(10, 12)) + 7) // 8 * 8
    b = bytearray(b[:end])
    put32(b, lo + 28, 0)
    b[10] = 2
    put32(b, 24, len(b))
    return fix_crc(b)


def u32(b, off):
    return struct.unpack_from("<I", b, off)[0]


def put32(b, off, v):
    struct.pack_into("<I", b, off, v & 0xFFFFFFFF)


def putf32(b, off, v):
    struct.pack_into("<f", b, off, v)


def putf64(b, off, v):
    struct.pack_into("<d", b, off, v)


def fix_crc(b):
    put32(b, 28, zlib.crc32(bytes(b[:28]) + bytes(b[32:])))
    return b


def sec(i, field):  # section directory entry i: 0 kind, 4 reserved, 8 offset, 12 length
    return 128 + 16 * i + field


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    mdpm = sys.argv[1]
    with open(os.path.join(ROOT, "examples", "fig1.mdp")) as f:
        fig1 = f.read()
    os.makedirs(OUT, exist_ok=True)
    for name in os.listdir(OUT):
        if name.startswith(("ok-", "err", "bug-")) and name.endswith(".bin"):
            os.remove(os.path.join(OUT, name))
    files = {}

    base = compile_model(mdpm, fig1, "f32")  # 3 states x 3 actions, names, f32
    files["ok-fig1-f32.bin"] = base
    files["ok-fig1-u16.bin"] = compile_model(mdpm, fig1, "u16")
    files["ok-fig1-u8.bin"] = compile_model(mdpm, fig1, "u8")
    files["ok-corridor-u16-nonames.bin"] = compile_model(mdpm, CORRIDOR, "u16", "--no-names")
    files["ok-corridor-u8-names.bin"] = compile_model(mdpm, CORRIDOR, "u8")
    files["ok-one-state.bin"] = compile_model(mdpm, ONE, "f32", "--no-names")
    files["ok-one-state-names.bin"] = compile_model(mdpm, ONE, "u16")
    sixteen = compile_model(mdpm, SIXTEEN, "u8", "--no-names")
    files["ok-sixteen-u8.bin"] = sixteen

    def edit(fn, fix=True, src=base):
        b = bytearray(src)
        r = fn(b)
        b = r if isinstance(r, bytearray) else b
        return fix_crc(b) if fix else b

    L = len(base)
    st_off = u32(base, sec(0, 8))
    pr_off, pr_len = u32(base, sec(1, 8)), u32(base, sec(1, 12))
    sn_off = u32(base, sec(2, 8))
    an_off, an_len = u32(base, sec(3, 8)), u32(base, sec(3, 12))

    evil = {
        # truncation: the loader must not read past what it was given
        "err6-empty.bin": lambda b: bytearray(),
        "err6-header-cut.bin": lambda b: b[:191],
        "err6-truncated.bin": lambda b: b[:L - 8],
        "err6-claims-more.bin": lambda b: put32(b, 24, L + 8),
        "err7-wrong-magic.bin": lambda b: b.__setitem__(1, ord("X")),
        "err7-text.bin": lambda b: bytearray(b"not a metric file\n" * 12),
        "err8-newer-major.bin": lambda b: b.__setitem__(8, 2),
        "ok-newer-minor.bin": lambda b: b.__setitem__(10, 7),
        "err9-byte-swapped-endian-tag.bin": lambda b: put32(b, 16, 0x04030201),
        "err10-byte-swapped-float-tag.bin": lambda b: put32(b, 20, 0x0040B943),
        "err12-header-too-small.bin": lambda b: put32(b, 12, 100),
        "err12-header-unaligned.bin": lambda b: put32(b, 12, 196),
        "err12-header-past-end.bin": lambda b: put32(b, 12, L + 8),
        "err13-pairs-overflow-32bit.bin": lambda b: (put32(b, 32, 0x10000), put32(b, 36, 0x10000)),
        "err13-pair-triangle-overflow.bin": lambda b: (put32(b, 32, 70000), put32(b, 36, 1)),
        "err13-max-counts.bin": lambda b: (put32(b, 32, 0xFFFFFFFF), put32(b, 36, 0xFFFFFFFF)),
        "err12-zero-states.bin": lambda b: put32(b, 32, 0),
        "err12-zero-actions.bin": lambda b: put32(b, 36, 0),
        "err12-unknown-precision.bin": lambda b: put32(b, 40, 9),
        "err12-unknown-flag.bin": lambda b: put32(b, 44, u32(b, 44) | 0x80),
        "err12-unknown-ground.bin": lambda b: put32(b, 48, 3),
        "err12-gamma-above-1.bin": lambda b: putf64(b, 64, 1.5),
        "err12-gamma-nan.bin": lambda b: putf64(b, 64, math.nan),
        "err12-tol-negative.bin": lambda b: putf64(b, 88, -1e-6),
        "err12-bound-infinite.bin": lambda b: putf64(b, 104, math.inf),
        "err12-f32-scale-not-1.bin": lambda b: putf32(b, 112, 0.5),
        "err12-reserved-set.bin": lambda b: b.__setitem__(121, 1),
        "err12-wrong-section-kind.bin": lambda b: put32(b, sec(1, 0), 7),
        "err12-section-reserved-set.bin": lambda b: put32(b, sec(2, 4), 1),
        "err15-misaligned-section.bin": lambda b: put32(b, sec(1, 8), pr_off + 4),
        "err16-section-past-end.bin": lambda b: put32(b, sec(1, 8), L + 64),
        "err16-section-runs-past-end.bin": lambda b: put32(b, sec(3, 12), an_len + 64),
        "err16-section-in-header.bin": lambda b: put32(b, sec(1, 8), 64),
        "err16-offset-wraps.bin": lambda b: (put32(b, sec(1, 8), 0xFFFFFFF8)),
        "err16-length-wraps.bin": lambda b: put32(b, sec(3, 12), 0xFFFFFFF8),
        "err17-overlapping-names.bin": lambda b: put32(b, sec(3, 8), sn_off),
        "err17-metric-overlaps-names.bin": lambda b: put32(b, sec(2, 8), pr_off),
        "err14-section-length-off.bin": lambda b: put32(b, sec(1, 12), pr_len - 4),
        "err14-trailing-bytes.bin": lambda b: b + bytearray(8),
        "err14-counts-disagree.bin": lambda b: put32(b, 32, 100),
        "err19-nan-distance.bin": lambda b: put32(b, pr_off + 8, 0x7FC00000),
        "err19-infinite-distance.bin": lambda b: put32(b, st_off, 0x7F800000),
        "err19-negative-distance.bin": lambda b: put32(b, pr_off, 0xBF800000),
        "err19-negative-zero.bin": lambda b: put32(b, pr_off + pr_len - 4, 0x80000000),
        "err18-name-without-terminator.bin": lambda b: b.__setitem__(an_off + an_len - 1, ord("x")),
        "err18-empty-name.bin": lambda b: b.__setitem__(sn_off, 0),
        "err18-names-but-flag-clear.bin": lambda b: put32(b, 44, u32(b, 44) & ~1),
    }
    keep_crc = {"err6-empty.bin", "err6-header-cut.bin", "err6-truncated.bin", "err7-text.bin"}
    for name, fn in evil.items():
        files[name] = edit(fn, fix=name not in keep_crc)
    # checksum: one changed byte, CRC left alone
    files["err11-crc-mismatch.bin"] = edit(lambda b: b.__setitem__(10, 7), fix=False)
    files["err11-value-flipped.bin"] = edit(lambda b: b.__setitem__(pr_off + 5, b[pr_off + 5] ^ 1), fix=False)
    # flag-but-no-names must start from a file without names
    files["err18-flag-but-no-names.bin"] = edit(lambda b: put32(b, 44, u32(b, 44) | 1),
                                                src=files["ok-corridor-u16-nonames.bin"])
    u16 = files["ok-corridor-u16-nonames.bin"]
    files["err12-u16-scale-nan.bin"] = edit(lambda b: put32(b, 116, 0x7FC00000), src=u16)
    files["err12-u16-scale-negative.bin"] = edit(lambda b: putf32(b, 112, -1.0), src=u16)

    # Regression tests of findings (tests/fuzz/README.md).
    # The float runtime decodes q * scale in binary32: a huge scale overflowed.
    files["err12-scale-overflows-binary32.bin"] = edit(
        lambda b: (put32(b, 116, 0x7F7FFFFF), put32(b, 112, 0x7F7FFFFF)),
        src=files["ok-fig1-u8.bin"])
    # The last four bytes (the harness's probe offset) are 0xFFFFFFF8:
    # mdpm_rt_param_bits(m, 0xFFFFFFF8) passed an `offset + 8 <= 192` test.
    s_len = len(sixteen)
    assert u32(sixteen, sec(1, 8)) + u32(sixteen, sec(1, 12)) == s_len
    files["ok-param-bits-probe-wraps.bin"] = edit(lambda b: put32(b, s_len - 4, 0xFFFFFFF8),
                                                 src=sixteen)

    # The states store (compile --store states): every precision, then one
    # edit per reader check of its sections (formats/mdpm-metric.md 11-16).
    for prec in ("f32", "u16", "u8"):
        files[f"ok-states-fig1-{prec}.bin"] = compile_model(mdpm, fig1, prec, "--store", "states")
    files["ok-states-corridor-u8-nonames.bin"] = compile_model(mdpm, CORRIDOR, "u8", "--store", "states",
                                                               "--no-names")
    files["ok-states-one-state.bin"] = compile_model(mdpm, ONE, "u16", "--store", "states")
    files["ok-states-rewards-u16.bin"] = compile_model(mdpm, fig1, "u16", "--store", "states",
                                                       "--reward-weight", "0.1")
    sb = compile_model(mdpm, CORRIDOR, "f32", "--store", "states")
    files["ok-states-corridor-f32.bin"] = sb
    par = u32(sb, sec(4, 8))
    rows, succ, mass = u32(sb, sec(7, 8)), u32(sb, sec(8, 8)), u32(sb, sec(9, 8))
    # the first row with two successors (one-byte row starts and indices)
    wide = next(r for r in range(u32(sb, 36) * u32(sb, 32)) if sb[rows + r + 1] - sb[rows + r] >= 2)
    w0 = succ + sb[rows + wide]
    states_evil = {
        "err24-pairs-reader.bin": None,  # valid: mdpm_rt_open alone refuses it (the harness opens both)
        "err12-states-header-short.bin": lambda b: put32(b, 12, 192),
        "err12-states-kind.bin": lambda b: put32(b, sec(6, 0), 2),
        "err15-states-misaligned.bin": lambda b: put32(b, sec(8, 8), succ + 4),
        "err17-states-overlap.bin": lambda b: put32(b, sec(9, 8), succ),
        "err14-states-params-length.bin": lambda b: put32(b, sec(4, 12), 48),
        "err12-states-width.bin": lambda b: b.__setitem__(par + 13, 3),
        "err12-states-support-zero.bin": lambda b: put32(b, par, 0),
        "err12-states-coef-nan.bin": lambda b: put32(b, par + 20, 0x7FC00000),
        "err19-states-code-mul-huge.bin": lambda b: put32(b, par + 24, 0x7E000000),
        "err25-states-first-row.bin": lambda b: b.__setitem__(rows, 1),
        "err25-states-empty-row.bin": lambda b: b.__setitem__(rows + 2, b[rows + 1]),
        "err26-states-successor-range.bin": lambda b: b.__setitem__(succ, 3),
        "err26-states-successor-unsorted.bin": lambda b: b.__setitem__(w0 + 1, b[w0]),
        "err27-states-mass-zero.bin": lambda b: put32(b, mass, 0),
        "err27-states-mass-sum.bin": lambda b: put32(b, mass, u32(b, mass) + 1),
    }
    for name, fn in states_evil.items():
        if fn is not None:
            files[name] = edit(fn, src=sb)

    # the learner section (format 1.2): a pairs and a states file, and one
    # edit per check-11 failure.  The compiler writes 1.3 (a goal table
    # after the sections); without the table the bytes are 1.2's exactly.
    gb = compile_model(mdpm, fig1, "f32", "--learner", "auto")
    lb = strip_goals(gb)
    files["ok-fig1-learner-f32.bin"] = lb
    files["ok-corridor-learner-states-u8.bin"] = strip_goals(compile_model(
        mdpm, CORRIDOR, "u8", "--learner", "auto", "--store", "states"))
    # the goal table (format 1.3): mdpm_rt_open accepts every edit below but
    # the first; mdpm_rt_goals_open refuses all but the ok-goals-fig1 ones
    glo = u32(gb, sec(10, 8))
    gt = glo + (u32(gb, sec(10, 12)) + 7) // 8 * 8  # the table's head
    files["ok-goals-fig1-f32.bin"] = gb
    files["ok-goals-corridor-states-u8.bin"] = compile_model(
        mdpm, CORRIDOR, "u8", "--learner", "auto", "--store", "states")
    goals_evil = {
        "err12-goals-word-2.bin": lambda b: put32(b, glo + 28, 2),
        "ok-goals-bad-eps-0.bin": lambda b: put32(b, gt, 0),
        "ok-goals-bad-eps-1.bin": lambda b: put32(b, gt, 0x3F800000),
        "ok-goals-bad-eps-nan.bin": lambda b: put32(b, gt, 0x7FC00000),
        "ok-goals-bad-reserved.bin": lambda b: put32(b, gt + 4, 1),
        "ok-goals-bad-empty-row.bin": lambda b: b.__setitem__(gt + 8, b[gt + 8] & 0xF0),
        "ok-goals-bad-padding.bin": lambda b: b.__setitem__(len(b) - 1, 0x5A),
        "ok-goals-bad-truncated.bin": lambda b: (b.__delitem__(slice(len(b) - 8, len(b))), put32(b, 24, len(b))),
        "ok-goals-bad-word-0.bin": lambda b: put32(b, glo + 28, 0),
    }
    for name, fn in goals_evil.items():
        files[name] = edit(fn, src=gb)
    lo, ll = u32(lb, sec(10, 8)), u32(lb, sec(10, 12))
    hops = lo + 32 + 16 * u32(lb, lo)
    learner_evil = {
        "err12-learner-header-short.bin": lambda b: put32(b, 12, 288),
        "err12-learner-kind.bin": lambda b: put32(b, sec(10, 0), 12),
        "err16-learner-entry5-not-empty.bin": lambda b: put32(b, sec(5, 12), 8),
        "err15-learner-misaligned.bin": lambda b: put32(b, sec(10, 8), lo + 4),
        "err17-learner-overlap.bin": lambda b: put32(b, sec(10, 8), u32(b, sec(0, 8))),
        "err16-learner-past-end.bin": lambda b: put32(b, sec(10, 12), ll + 64),
        "err14-learner-length.bin": lambda b: put32(b, sec(10, 12), ll - 1),
        "err12-learner-rows-zero.bin": lambda b: put32(b, lo, 0),
        "err12-learner-hop-bytes.bin": lambda b: b.__setitem__(lo + 8, 3),
        "err19-learner-sigma-nan.bin": lambda b: put32(b, lo + 32 + 8, 0x7FC00000),
        "err19-learner-member.bin": lambda b: put32(b, lo + 32 + 4, 2),
        "err19-learner-last-row.bin": lambda b: put32(b, lo + 32 + 16 * (u32(b, lo) - 1), 7),
        "err19-learner-hop-code.bin": lambda b: b.__setitem__(hops, u32(b, lo + 4) + 1),
    }
    for name, fn in learner_evil.items():
        files[name] = edit(fn, src=lb)

    for name, data in sorted(files.items()):
        with open(os.path.join(OUT, name), "wb") as f:
            f.write(bytes(data))
    print(f"{len(files)} files in {os.path.relpath(OUT, ROOT)}")


if __name__ == "__main__":
    main()
