# SPDX-License-Identifier: MIT
"""examples/walkthrough.py runs and draws its plot.  matplotlib is
required (scripts/deps.sh test installs python3-matplotlib): without it the
script fails with ImportError and so does this test -- nothing is skipped."""
import os
import re
import struct
import subprocess
import sys

ROOT = os.environ.get("MDPM_SOURCE_ROOT", os.path.join(os.path.dirname(__file__), "..", ".."))


def test_walkthrough(tmp_path):
    out = tmp_path / "w.png"
    r = subprocess.run([sys.executable, os.path.join(ROOT, "examples", "walkthrough.py"), str(out)],
                       capture_output=True, text=True, env=dict(os.environ), timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    lines = r.stdout.splitlines()
    # a 6 x 5 grid with four moves (the script's constants)
    assert lines[0] == "model: 30 states, 4 actions"
    curves = {}
    for ln in lines:
        mt = re.match(r"accuracy, (\w+): +(.*)", ln)
        if mt:
            curves[mt.group(1)] = [float(v) for v in mt.group(2).split()]
    assert set(curves) == {"eer", "random"}
    for c in curves.values():
        assert len(c) == 12 and all(0 <= v <= 1 for v in c)
        # both start from the same single demonstrated state
    assert curves["eer"][0] == curves["random"][0]
    assert lines[-1] == f"plot: {out}"
    # a PNG of 10 x 4 inches at 80 dpi
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    assert struct.unpack(">II", data[16:24]) == (800, 320)
