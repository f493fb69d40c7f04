# SPDX-License-Identifier: MIT
"""Timings quoted in docs/python.md (not part of `meson test`).

    PYTHONPATH=build/python /usr/bin/python3 tests/python/bench_python.py cli [--runs 5] [--threads N]
    PYTHONPATH=build/python /usr/bin/python3 tests/python/bench_python.py rl   # apt-get install python3-pot
    PYTHONPATH=build/python /usr/bin/python3 tests/python/bench_python.py sparse

cli: `mdpm compile` against mdpm.compile() on `mdpm gen random --states 50
     --actions 10 --seed 3`, paired runs alternating in one script, wall
     clock and CPU time (user + sys, all threads); the Python side includes
     reading the model, as the CLI does.
rl:  the lax bisimulation metric of rl_metrics_aaai2021 written in its style
     (a Python loop calling POT's ot.emd2 for every (s, a, t, b) on every
     sweep, from d = 0) against mdpm.compile(ground_weight=0,
     reward_weight=1), on random 10- and 25-state models with rewards.
sparse: peak memory (ru_maxrss, each side in a fresh child process) of a
     1500-state, 4-action model with 10 successors per row and R (n, m)
     built from a scipy csr_matrix against building the dense array and
     calling Model(P, R), in units of one n*m*n float64 table.
"""

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import mdpm

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
CLI = os.environ.get("MDPM", os.path.join(ROOT, "build", "tools", "mdpm"))


def bench_cli(runs, threads):
    tmp = tempfile.mkdtemp()
    model = os.path.join(tmp, "r50.mdp")
    subprocess.run([CLI, "gen", "random", "--states", "50", "--actions", "10", "--seed", "3",
                    "-o", model], check=True)
    out = os.path.join(tmp, "r50.mdpm")
    targs = ["--threads", str(threads)] if threads else []
    wall = {"cli": [], "py": []}
    cpu = {"cli": [], "py": []}

    def run_cli():
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        subprocess.run([CLI, "compile", model, "-o", out, "--precision", "f32", "--quiet", *targs],
                       check=True)
        w = time.perf_counter() - t
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        return w, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)

    def run_py():
        c = time.process_time()
        t = time.perf_counter()
        met = mdpm.compile(mdpm.Model.read(model), precision="f32", threads=threads or None)
        w = time.perf_counter() - t
        c = time.process_time() - c
        assert met.data == open(out, "rb").read()
        return w, c

    for k in range(runs):
        # alternate the order so that drift in the machine's load is shared
        order = (("py", run_py), ("cli", run_cli)) if k % 2 else (("cli", run_cli), ("py", run_py))
        for name, fn in order:
            w, c = fn()
            wall[name].append(w)
            cpu[name].append(c)
        print(f"run {k}: wall cli {wall['cli'][-1]:.3f} s python {wall['py'][-1]:.3f} s; "
              f"cpu cli {cpu['cli'][-1]:.3f} s python {cpu['py'][-1]:.3f} s", flush=True)
    for what, d in (("wall", wall), ("cpu", cpu)):
        ratios = [p / c for p, c in zip(d["py"], d["cli"])]
        print(f"{what}: median cli {statistics.median(d['cli']):.3f} s, python "
              f"{statistics.median(d['py']):.3f} s, median paired ratio python/cli "
              f"{statistics.median(ratios):.3f}")


def lax_bisimulation_pot(P, R, gamma, tol):
    """The rl_metrics_aaai2021 style: a Python loop over (s, t, a, b) calling
    ot.emd2 cold on every sweep, from d = 0, Hausdorff over actions."""
    import ot
    n, m, _ = P.shape
    d = np.zeros((n, n))
    thr = tol * (1 - gamma) / gamma
    sweeps = 0
    while True:
        D = np.zeros((n, m, n, m))
        new = np.zeros((n, n))
        for s in range(n):
            for t in range(n):
                for a in range(m):
                    for b in range(m):
                        emd = ot.emd2(P[s, a], P[t, b], d)
                        D[s, a, t, b] = abs(R[s, a] - R[t, b]) + gamma * emd
                new[s, t] = max(np.max(np.min(D[s, :, t, :], axis=1)),
                                np.max(np.min(D[s, :, t, :], axis=0)))
        change = np.max(np.abs(new - d))
        d = new
        sweeps += 1
        if change <= thr:
            return d, D, sweeps


def bench_rl():
    for n, m in ((10, 4), (25, 4)):
        with tempfile.TemporaryDirectory() as tmp:
            f = os.path.join(tmp, "m.mdp")
            subprocess.run([CLI, "gen", "random", "--states", str(n), "--actions", str(m),
                            "--seed", "1", "-o", f], check=True)
            P = mdpm.Model.read(f).P
        R = np.random.default_rng(1).random((n, m))
        t = time.perf_counter()
        d_ref, D_ref, sweeps = lax_bisimulation_pot(P, R, 0.9, 1e-6)
        t_pot = time.perf_counter() - t
        model = mdpm.Model(P, R)
        times = []
        for _ in range(5):
            t = time.perf_counter()
            met = mdpm.compile(model, gamma=0.9, ground_weight=0, reward_weight=1)
            times.append(time.perf_counter() - t)
        t_mdpm = statistics.median(times)
        agree = (f"; max |d - d_pot| {np.max(np.abs(met.states - d_ref)):.2g}, "
                 f"max |D - D_pot| {np.max(np.abs(met.pairs - D_ref)):.2g}")
        print(f"{n} states x {m} actions: POT loop {t_pot:.2f} s ({sweeps} sweeps), mdpm "
              f"{t_mdpm * 1e3:.1f} ms (median of 5, {met.info['iterations']} iterations): "
              f"{t_pot / t_mdpm:.0f}x{agree}", flush=True)


SPARSE_CHILD = """
import resource, sys, time
import numpy as np, scipy.sparse as sp
import mdpm
n, m, k = 1500, 4, 10
rng = np.random.default_rng(0)
rows = np.repeat(np.arange(n * m), k)
cols = rng.integers(0, n, rows.size)
probs = np.full(rows.size, 1.0 / k)
R = rng.random((n, m))
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t = time.perf_counter()
if sys.argv[1] == "sparse":
    mo = mdpm.Model(sp.csr_matrix((probs, (rows, cols)), shape=(n * m, n)), R)
else:
    P = np.zeros((n * m, n))
    np.add.at(P, (rows, cols), probs)
    mo = mdpm.Model(P.reshape(n, m, n), R)
dt = time.perf_counter() - t
print((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - base) * 1024 / (n * m * n * 8), dt)
"""


def bench_sparse():
    got = {}
    for side in ("sparse", "dense"):
        r = subprocess.run([sys.executable, "-c", SPARSE_CHILD, side], capture_output=True, text=True,
                           check=True)
        tables, secs = map(float, r.stdout.split())
        got[side] = tables
        print(f"{side}: peak {tables:.1f} tables of n*m*n doubles (69 MB each), {secs:.2f} s", flush=True)
    print(f"dense / sparse peak: {got['dense'] / got['sparse']:.2f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=["cli", "rl", "sparse"])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--threads", type=int, default=0, help="0: the default (one per CPU)")
    a = ap.parse_args()
    if a.what == "sparse":
        return bench_sparse()
    bench_cli(a.runs, a.threads) if a.what == "cli" else bench_rl()


if __name__ == "__main__":
    sys.exit(main())
