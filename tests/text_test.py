#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""text_test.py -- no raw control byte from any input reaches the terminal.

Every byte 0x00-0x1f, 0x7f and 0x80-0xff is put into every place a user's
text enters mdpm -- names and numbers in model files, ground files and
demonstrations, a metric file's name tables, the file names themselves, and
command-line arguments (unknown options, option values, experiment and help
names) -- and every command is run on it.  Everything printed on stdout and
stderr must be valid UTF-8 without C1 controls (U+0080..U+009F), with no C0
control byte other than newline (and tab on stdout, the TSV separator) and
no DEL.  No command may crash: the exit status is 0, 1 or 2.

The check is written here, independently of mdpm_text_check: Python's strict
UTF-8 decoder (which refuses overlong forms, surrogates and code points past
U+10FFFF) and a scan of the decoded characters.

Needs MDPM (the binary) and MDPM_EXAMPLES (the examples folder).
"""
import os
import struct
import subprocess
import sys
import tempfile
import zlib

MDPM = os.environ["MDPM"]
EX = os.environ["MDPM_EXAMPLES"]
HOSTILE = list(range(0x00, 0x20)) + [0x7F] + list(range(0x80, 0x100))

failures = []
runs = 0


def bad_text(data, allow_tab):
    """The reason `data` may not reach a terminal, or None."""
    try:
        text = data.decode("utf-8", errors="strict")
    except UnicodeDecodeError as e:
        return "invalid UTF-8 at byte %d (%r)" % (e.start, data[max(0, e.start - 10):e.start + 10])
    for i, ch in enumerate(text):
        c = ord(ch)
        if ch == "\n" or (allow_tab and ch == "\t"):
            continue
        if c < 0x20 or c == 0x7F or 0x80 <= c <= 0x9F:
            return "raw control U+%04X at character %d (%r)" % (c, i, text[max(0, i - 20):i + 20])
    return None


def run(label, args, stdin=None):
    global runs
    runs += 1
    p = subprocess.run([MDPM] + args, input=stdin, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       timeout=120)
    if p.returncode not in (0, 1, 2):
        failures.append("%s: exit status %d" % (label, p.returncode))
    for name, data, tab in (("stdout", p.stdout, True), ("stderr", p.stderr, False)):
        why = bad_text(data, tab)
        if why:
            failures.append("%s: %s: %s" % (label, name, why))
    return p


def write(path, data):
    with open(path, "wb") as f:
        f.write(data)


def patch_crc(img):
    """The metric file's CRC-32 over [0,28) ++ [32,end) (formats/mdpm-metric.md)."""
    crc = zlib.crc32(img[32:], zlib.crc32(img[:28])) & 0xFFFFFFFF
    return img[:28] + struct.pack("<I", crc) + img[32:]


FIG1 = open(os.path.join(EX, "fig1.mdp"), "rb").read()


def model_with(b):
    """Models with the hostile byte in a state name, an action name, a number,
    a keyword and an unknown name in a T: line."""
    B = bytes([b])
    return {
        "state-name": FIG1.replace(b"states: s1 s2 s3", b"states: s1 s" + B + b"2 s3"),
        "action-name": FIG1.replace(b"actions: a b c", b"actions: a b" + B + b" c"),
        "number": FIG1.replace(b"T: a : s1 : s1 1.0", b"T: a : s1 : s1 1" + B + b"0"),
        "title": FIG1.replace(b"T: a : s1 : s1 1.0", b"T: a : s1 : s1 1\x1b]0;T" + B + b"\x07"),
        "unknown-name": FIG1.replace(b"T: a : s1 : s1 1.0", b"T: a : s" + B + b"x : s1 1.0"),
        "keyword": FIG1.replace(b"values: reward", b"val" + B + b"ues: reward"),
        "discount": FIG1.replace(b"discount: 0.95", b"discount: 0.9" + B),
    }


def main():
    tmp = tempfile.mkdtemp(prefix="mdpm-text.")
    good_model = os.path.join(tmp, "fig1.mdp")
    write(good_model, FIG1)
    metric = os.path.join(tmp, "fig1.mdpm")
    p = subprocess.run([MDPM, "compile", good_model, "-o", metric, "--precision", "f32", "--quiet",
                        "--gamma", "0.9"])
    assert p.returncode == 0, "cannot compile fig1"
    img = open(metric, "rb").read()
    # the name tables: "s1\0s2\0s3\0" then "a\0b\0c\0"
    at = img.index(b"s1\x00s2\x00s3\x00")
    demo = os.path.join(tmp, "ok.demo")
    write(demo, b"s1 c\n")

    for b in HOSTILE:
        B = bytes([b])
        tag = "byte 0x%02x" % b
        # --- model files: every reader of a model
        for kind, text in model_with(b).items():
            path = os.path.join(tmp, "m.mdp")
            write(path, text)
            out = os.path.join(tmp, "m.mdpm")
            cmds = [["compile", path, "-o", out, "--quiet"], ["solve", path],
                    ["demo", path, "--count", "2"]]
            if kind in ("state-name", "number"):  # the slowest reader of all
                cmds.append(["experiment", "model", "--model", path, "--quick", "--trials", "1",
                             "--quiet", "--no-plot", "--out", os.path.join(tmp, "xp")])
            for args in cmds:
                run("%s: %s model: %s" % (tag, kind, args[0]), args)
            if os.path.exists(out):
                # a model the reader accepted (bytes >= 0x80 in a valid
                # sequence, say): every command on its metric prints it safely
                for args in (["inspect", out], ["inspect", out, "--json"], ["verify", out],
                             ["dump", out, "--pairs"], ["export-c", out]):
                    run("%s: %s model, metric: %s" % (tag, kind, args[0]), args)
                os.unlink(out)
        # --- ground files
        for kind, line in (("name", b"s1 s" + B + b"2 0.5\n"), ("number", b"s1 s2 0.5" + B + b"\n"),
                           ("title", b"s1 s2 \x1b]0;X" + B + b"\x07\n")):
            g = os.path.join(tmp, "g.txt")
            write(g, line)
            run("%s: ground %s" % (tag, kind),
                ["compile", good_model, "-o", os.path.join(tmp, "g.mdpm"), "--ground", g, "--quiet"])
        # --- demonstrations
        for kind, line in (("state", b"s" + B + b"1 c\n"), ("action", b"s1 c" + B + b"\n"),
                           ("comment", b"# " + B + b"\ns1 c\n")):
            d = os.path.join(tmp, "d.demo")
            write(d, line)
            for cmd in ("classify", "query"):
                run("%s: demo %s: %s" % (tag, kind, cmd), [cmd, metric, d, "--sigma", "0.1", "--names"])
        # --- a metric file's name table (s2 -> s<b>; the CRC made valid again)
        m2 = os.path.join(tmp, "n.mdpm")
        write(m2, patch_crc(img[:at + 4] + B + img[at + 5:]))
        for args in (["inspect", m2], ["inspect", m2, "--json"], ["verify", m2], ["dump", m2, "--states"],
                     ["export-c", m2], ["classify", m2, demo, "--sigma", "0.1", "--names"],
                     ["query", m2, demo, "--sigma", "0.1", "--names"]):
            run("%s: metric name table: %s" % (tag, args[0]), args)
        # --- file names (no NUL or / in a name)
        if b not in (0x00, 0x2F):
            try:
                fname = os.path.join(tmp.encode(), b"f" + B + b".mdp")
                write(fname, model_with(b)["number"])
                fm = os.path.join(tmp.encode(), b"f" + B + b".mdpm")
                write(fm, b"not a metric\n")
                for args in ([b"compile", fname, b"-o", fm], [b"solve", fname], [b"inspect", fm],
                             [b"inspect", fname], [b"export-c", fm], [b"dump", fm, b"--states"]):
                    run("%s: file name: %s" % (tag, args[0].decode()), args)
                os.unlink(fname)
                os.unlink(fm)
            except OSError:
                pass
        # --- command-line arguments (no NUL in an argument)
        if b != 0x00:
            A = b"x" + B + b"y"
            for args in ([b"--" + A], [b"help", A], [A],
                         [b"compile", good_model.encode(), b"-o", b"/dev/null", b"--" + A],
                         [b"compile", good_model.encode(), b"-o", b"/dev/null", b"--gamma", A],
                         [b"compile", good_model.encode(), b"-o", b"/dev/null", b"--precision", A],
                         [b"compile", good_model.encode(), b"-o", b"/dev/null", b"--ground", A],
                         [b"inspect", metric.encode(), b"--" + A],
                         [b"dump", metric.encode(), b"--" + A],
                         [b"export-c", metric.encode(), b"--name", A],
                         [b"gen", A], [b"gen", b"random", b"--" + A], [b"gen", b"random", b"--states", A],
                         [b"solve", good_model.encode(), b"--" + A],
                         [b"solve", good_model.encode(), b"--gamma", A],
                         [b"solve", good_model.encode(), b"--reward", A],
                         [b"demo", good_model.encode(), b"--count", A],
                         [b"experiment", A, b"--quiet"],
                         [b"experiment", b"table1", b"--" + A],
                         [b"experiment", b"table1", b"--ground", A],
                         [b"classify", metric.encode(), demo.encode(), b"--" + A],
                         [b"classify", metric.encode(), demo.encode(), b"--sigma", A],
                         [b"query", metric.encode(), demo.encode(), b"--strategy", A]):
                run("%s: argument: %s" % (tag, b" ".join(args[:2]).decode("latin-1")), args)

    print("%d runs, %d failures" % (runs, len(failures)))
    for f in failures[:60]:
        print("FAIL", f)
    if len(failures) > 60:
        print("... %d more" % (len(failures) - 60))
    subprocess.run(["rm", "-rf", tmp])
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
