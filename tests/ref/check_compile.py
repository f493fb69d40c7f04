#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""End-to-end comparison of ``mdpm compile`` / ``mdpm dump`` with mdpm_ref.py.

For every case a seeded random MDP is written in one of Cassandra's forms,
compiled by the tool with ``--precision f32 --tol 1e-7`` and a case-specific
set of flags, dumped with ``--states`` and ``--pairs``, and every value is
compared with the independent reference:  |tool - ref| <= 1e-5 + 1e-6 |ref|.
The dump layout is checked too (headers, line count, index order, %.9g
formatting, exact zeros on the diagonal).  Hand-worked models are also
checked against their closed-form values.  Malformed models must make
``compile`` exit with status 2, print ``<path>:<line>:<col>: message`` as the
first line of stderr, and leave no output file.

Usage::

    /usr/bin/python3 tests/ref/check_compile.py [--quick] [--ref-only]
                                                [--case SUBSTR] [--keep]

The tool is $MDPM (default /work/main/build/tools/mdpm).  ``--quick`` is the
CI subset (< 60 s on two cores).  ``--ref-only`` skips the tool (times the
reference only).  Prints one ``ok``/``FAIL`` line per case and finally
``N passed, M failed``; exits 1 if anything failed.
"""

import argparse
import itertools
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

sys.dont_write_bytecode = True          # keep tests/ref free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mdpm_ref as ref  # noqa: E402

MDPM = os.environ.get("MDPM", "/work/main/build/tools/mdpm")
if os.sep in MDPM:
    MDPM = os.path.abspath(MDPM)     # malformed cases run in another cwd
ATOL, RTOL = 1e-5, 1e-6
TIMEOUT = 600


class Case:
    def __init__(self, name, quick, flags, model=None, text=None, gen=None, form=None,
                 expect_states=None):
        self.name = name
        self.quick = quick
        self.flags = flags              # dict: gamma, ground_weight, reward_weight, ground
        self.model = model              # ref.Model (hand-made) or None
        self.text = text                # Cassandra text for hand-made models
        self.gen = gen                  # kwargs for ref.generate_model
        self.form = form
        self.expect_states = expect_states   # {(x, y): closed-form value}


# ----------------------------------------------------------------- hand cases

HAND_2STATE = """# two states, two actions: hand-worked, d*(0,1) = (.5 c_r + c_g)/(1 - gamma)
discount: 0.95
values: reward
states: 2
actions: 2
T: 0 : 0 : 0 1.0
T: 1 : 0 : 1 1.0
T: * : 1 : 1 1.0
R: 0 : 0 : 0 1.0
R: 1 : 1 : 1 0.5
"""

HAND_4STATE = """# 0 -> {1: .5, 2: .5}; 3 -> {1: .25, 2: .75}; 1, 2 absorbing
discount: 0.95
values: reward
states: 4
actions: 1
T: 0
0.0 0.5 0.5 0.0
0.0 1.0 0.0 0.0
0.0 0.0 1.0 0.0
0.0 0.25 0.75 0.0
"""

HAND_CYCLE = """# deterministic 3-cycle, r = (1, 0, 0): d01 = 10/7, d12 = 6/7, d20 = 12/7
discount: 0.95
values: reward
states: s0 s1 s2
actions: go
T: go : s0 : s1 1.0
T: go : s1 : s2 1.0
T: go : s2 : s0 1.0
R: go : s0 : * 1.0
"""


HAND_DISCONNECTED = """# components {0,1,2} (path 0-1-2), {3,4}, {5}: hops d0 = 1/2, 1, or 1 across
discount: 0.95
values: reward
states: 6
actions: 2
T: 0 : 0 : 1 1.0
T: 0 : 1 : 2 1.0
T: 0 : 2 : 2 1.0
T: 0 : 3 : 4 1.0
T: 0 : 4 : 3 1.0
T: * : 5 : 5 1.0
T: 1 : 0
0.5 0.5 0.0 0.0 0.0 0.0
T: 1 : 1
0.3 0.0 0.7 0.0 0.0 0.0
T: 1 : 2 : 1 1.0
T: 1 : 3
0.0 0.0 0.0 0.6 0.4 0.0
T: 1 : 4 : 4 1.0
R: 0 : * : * 0.25
R: 1 : 1 : * -0.5
R: 1 : 3 : 3 1.0
"""


def _sym(d):
    out = {}
    for (x, y), v in d.items():
        out[(x, y)] = out[(y, x)] = v
    return out


def build_cases():
    """The comparison cases.  The tool documents (docs/metric.md, compile
    --help) that c_g + c_r <= 1 is required, so every case respects it."""
    C = []
    # --- quick (CI) subset -------------------------------------------------
    C.append(Case("q-sparse-g0.5-hops-defaults", True, dict(gamma=0.5),
                  gen=dict(seed=101, n=8, m=2), form="sparse"))
    C.append(Case("q-row-g0.8-zero-one-cr0.8", True,
                  dict(gamma=0.8, ground="zero-one", reward_weight=0.8),
                  gen=dict(seed=102, n=9, m=3), form="row"))
    C.append(Case("q-matrix-default-gamma", True, dict(),
                  gen=dict(seed=103, n=8, m=2), form="matrix"))
    C.append(Case("q-named-bisim-g0.5-cg0-cr0.5", True,
                  dict(gamma=0.5, ground_weight=0.0, reward_weight=0.5),
                  gen=dict(seed=104, n=8, m=3, bisimilar=True, names=True),
                  form="named"))
    C.append(Case("q-mixed-g0.8-cg0.3-cr0.7-hops", True,
                  dict(gamma=0.8, ground_weight=0.3, reward_weight=0.7, ground="hops"),
                  gen=dict(seed=105, n=8, m=2, mixed=True), form="mixed"))
    C.append(Case("q-hand-2state-g0.5-cg0.1-cr0.9", True,
                  dict(gamma=0.5, ground_weight=0.1, reward_weight=0.9),
                  text=HAND_2STATE, expect_states=_sym({(0, 1): 1.1})))
    C.append(Case("q-hand-4state-g0.5-cg0.5", True,
                  dict(gamma=0.5, ground_weight=0.5),
                  text=HAND_4STATE,
                  expect_states=_sym({(0, 1): .5, (0, 2): .5, (0, 3): .625, (1, 2): 1.0,
                                      (1, 3): .625, (2, 3): .375})))
    C.append(Case("q-hand-cycle-g0.5-cg0-cr1", True,
                  dict(gamma=0.5, ground_weight=0.0, reward_weight=1.0),
                  text=HAND_CYCLE,
                  expect_states=_sym({(0, 1): 10 / 7, (1, 2): 6 / 7, (0, 2): 12 / 7})))
    # --- full set ----------------------------------------------------------
    C.append(Case("q-hand-disconnected-hops-g0.5", True, dict(gamma=0.5, reward_weight=0.5),
                  text=HAND_DISCONNECTED))
    C.append(Case("f-sparse-13x4-g0.9-cr0.5", False, dict(gamma=0.9, reward_weight=0.5),
                  gen=dict(seed=201, n=13, m=4), form="sparse"))
    C.append(Case("f-row-12x3-g0.9-zero-one-cg0.2-cr0.8", False,
                  dict(gamma=0.9, ground="zero-one", ground_weight=0.2, reward_weight=0.8),
                  gen=dict(seed=202, n=12, m=3), form="row"))
    C.append(Case("q-matrix-11x4-g0.8-cg0.5-cr0.25", True,
                  dict(gamma=0.8, ground_weight=0.5, reward_weight=0.25),
                  gen=dict(seed=203, n=11, m=4), form="matrix"))
    C.append(Case("q-named-13x4-bisim-g0.9-zero-one-cg0.1-cr0.9", True,
                  dict(gamma=0.9, ground="zero-one", ground_weight=0.1, reward_weight=0.9),
                  gen=dict(seed=204, n=13, m=4, bisimilar=True, names=True), form="named"))
    C.append(Case("f-mixed-12x3-g0.9-cr0.6", False, dict(gamma=0.9, reward_weight=0.6),
                  gen=dict(seed=205, n=12, m=3, mixed=True), form="mixed"))
    C.append(Case("f-sparse-10x2-norewards-g0.5-zero-one-cr0.5", False,
                  dict(gamma=0.5, ground="zero-one", reward_weight=0.5),
                  gen=dict(seed=206, n=10, m=2, rewards=False), form="sparse"))
    C.append(Case("f-mixed-13x4-bisim-g0.8-cg0-cr1", False,
                  dict(gamma=0.8, ground_weight=0.0, reward_weight=1.0),
                  gen=dict(seed=207, n=13, m=4, bisimilar=True, mixed=True, n_uniform=3),
                  form="mixed"))
    C.append(Case("f-named-9x2-g0.5-cr0.5", False, dict(gamma=0.5, reward_weight=0.5),
                  gen=dict(seed=208, n=9, m=2, names=True), form="named"))
    C.append(Case("f-row-13x4-default-gamma-cg0.05-cr0.3", False,
                  dict(ground_weight=0.05, reward_weight=0.3),
                  gen=dict(seed=209, n=13, m=4), form="row"))
    C.append(Case("f-matrix-10x3-g0.9-zero-one-defaults", False,
                  dict(gamma=0.9, ground="zero-one"),
                  gen=dict(seed=210, n=10, m=3), form="matrix"))
    # A seeded sweep over sizes, forms and flags (full set only).
    rng = np.random.default_rng(2024)
    forms = ["sparse", "row", "matrix", "named", "mixed"]
    for i in range(15):
        form = forms[i % len(forms)]
        n, m = int(rng.integers(8, 14)), int(rng.integers(2, 5))
        gamma = [0.5, 0.8, 0.9][int(rng.integers(3))]
        cg = [None, 0.0, 0.1, 0.25][int(rng.integers(4))]
        cg_eff = 1 - gamma if cg is None else cg
        cr = [None, round(float(rng.uniform(0, 1 - cg_eff)), 3)][int(rng.integers(2))]
        if cg_eff == 0 and not cr:
            cr = 0.5                    # c_g = c_r = 0 would make d* = 0
        ground = [None, "hops", "zero-one"][int(rng.integers(3))]
        bis = bool(rng.random() < 0.3)
        flags = dict(gamma=gamma, ground_weight=cg, reward_weight=cr, ground=ground)
        name = "f-sweep%02d-%s-%dx%d-g%g-cg%s-cr%s-%s%s" % (
            i, form, n, m, gamma, cg, cr, ground or "default", "-bisim" if bis else "")
        C.append(Case(name, False, flags, form=form,
                      gen=dict(seed=300 + i, n=n, m=m, bisimilar=bis,
                               names=(form == "named"), mixed=(form == "mixed"))))
    return C


# ------------------------------------------------------------ malformed cases

_GOOD_HEAD = "discount: 0.95\nvalues: reward\nstates: 3\nactions: 2\n"
_GOOD_T1 = ("T: 1\n0.0 1.0 0.0\n0.0 0.0 1.0\n1.0 0.0 0.0\n")


def malformed_cases():
    """(name, text) pairs; every one must be rejected with status 2."""
    B = []
    B.append(("row-not-summing-to-1", _GOOD_HEAD + _GOOD_T1 +
              "T: 0 : 0\n0.5 0.3 0.1\nT: 0 : 1\n0.0 1.0 0.0\nT: 0 : 2\n0.0 0.0 1.0\n"))
    B.append(("negative-probability", _GOOD_HEAD + _GOOD_T1 +
              "T: 0 : 0 : 0 1.0\nT: 0 : 1 : 0 -0.5\nT: 0 : 1 : 2 1.5\nT: 0 : 2 : 2 1.0\n"))
    B.append(("unknown-state-name",
              "discount: 0.95\nvalues: reward\nstates: hall attic cellar\nactions: go stay\n"
              "T: stay : * : * 0.0\n"
              "T: stay : hall : hall 1.0\nT: stay : attic : attic 1.0\n"
              "T: stay : cellar : cellar 1.0\n"
              "T: go : hall : attic 1.0\nT: go : attic : nowhere 1.0\n"
              "T: go : cellar : hall 1.0\n"))
    B.append(("unknown-action-name",
              "discount: 0.95\nvalues: reward\nstates: hall attic\nactions: go stay\n"
              "T: go : hall : attic 1.0\nT: go : attic : hall 1.0\n"
              "T: jump : hall : hall 1.0\nT: stay : attic : attic 1.0\n"))
    B.append(("too-few-numbers-in-row", _GOOD_HEAD + _GOOD_T1 +
              "T: 0 : 0\n0.5 0.5\nT: 0 : 1\n0.0 1.0 0.0\nT: 0 : 2\n0.0 0.0 1.0\n"))
    B.append(("too-many-numbers-in-row", _GOOD_HEAD + _GOOD_T1 +
              "T: 0 : 0\n0.5 0.5 0.0 0.0\nT: 0 : 1\n0.0 1.0 0.0\nT: 0 : 2\n0.0 0.0 1.0\n"))
    B.append(("matrix-too-few-rows", _GOOD_HEAD + _GOOD_T1 +
              "T: 0\n0.0 1.0 0.0\n0.0 0.0 1.0\n"))
    B.append(("missing-row", _GOOD_HEAD + _GOOD_T1 +
              "T: 0 : 0 : 1 1.0\nT: 0 : 2 : 0 1.0\n"))
    B.append(("state-name-with-numeric-states", _GOOD_HEAD + _GOOD_T1 +
              "T: 0 : 0 : 1 1.0\nT: 0 : s1 : 2 1.0\nT: 0 : 2 : 0 1.0\n"))
    B.append(("state-index-out-of-range", _GOOD_HEAD + _GOOD_T1 +
              "T: 0 : 0 : 1 1.0\nT: 0 : 1 : 3 1.0\nT: 0 : 2 : 0 1.0\n"))
    B.append(("action-index-out-of-range", _GOOD_HEAD + _GOOD_T1 +
              "T: 0 : 0 : 1 1.0\nT: 0 : 1 : 2 1.0\nT: 0 : 2 : 0 1.0\nT: 2 : 0 : 0 1.0\n"))
    B.append(("states-count-vs-name-list",
              "discount: 0.95\nvalues: reward\nstates: 2\nactions: 1\n"
              "T: 0 : hall : hall 1.0\nT: 0 : attic : attic 1.0\n"))
    B.append(("garbage-token-line", _GOOD_HEAD + _GOOD_T1 +
              "T: 0 : 0 : 1 1.0\nT: 0 : 1 : 2 1.0\nfoo bar baz\nT: 0 : 2 : 0 1.0\n"))
    B.append(("garbage-after-number", _GOOD_HEAD + _GOOD_T1 +
              "T: 0 : 0 : 1 1.0abc\nT: 0 : 1 : 2 1.0\nT: 0 : 2 : 0 1.0\n"))
    B.append(("garbage-character", _GOOD_HEAD + _GOOD_T1 +
              "T: 0 : 0 : 1 1.0\nT: 0 : 1 : 2 1.0 @\nT: 0 : 2 : 0 1.0\n"))
    B.append(("nan-probability", _GOOD_HEAD + _GOOD_T1 +
              "T: 0 : 0 : 1 nan\nT: 0 : 1 : 2 1.0\nT: 0 : 2 : 0 1.0\n"))
    B.append(("inf-probability", _GOOD_HEAD + _GOOD_T1 +
              "T: 0 : 0\n0.0 inf 0.0\nT: 0 : 1 : 2 1.0\nT: 0 : 2 : 0 1.0\n"))
    B.append(("overflowing-reward", _GOOD_HEAD + _GOOD_T1 +
              "T: 0 : 0 : 1 1.0\nT: 0 : 1 : 2 1.0\nT: 0 : 2 : 0 1.0\n"
              "R: 0 : 0 : 1 1e999\n"))
    B.append(("missing-states-preamble",
              "discount: 0.95\nvalues: reward\nactions: 1\nT: 0 : 0 : 0 1.0\n"))
    B.append(("empty-file", ""))
    return B


# --------------------------------------------------------------------- helpers

def tool_flags(flags):
    out = []
    if flags.get("gamma") is not None:
        out += ["--gamma", repr(flags["gamma"])]
    if flags.get("ground_weight") is not None:
        out += ["--ground-weight", repr(flags["ground_weight"])]
    if flags.get("reward_weight") is not None:
        out += ["--reward-weight", repr(flags["reward_weight"])]
    if flags.get("ground") is not None:
        out += ["--ground", flags["ground"]]
    return out + ["--precision", "f32", "--tol", "1e-7"]


def run(args, cwd=None, timeout=TIMEOUT):
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=timeout)


def parse_dump(text, header, ncols, expected_keys):
    """Check a dump listing; return (values array, list of problems)."""
    problems = []
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    else:
        problems.append("output does not end with a newline")
    if not lines or lines[0] != header:
        problems.append("header %r != %r" % (lines[0] if lines else None, header))
        return None, problems
    body = lines[1:]
    if len(body) != len(expected_keys):
        problems.append("%d data lines, expected %d" % (len(body), len(expected_keys)))
        return None, problems
    vals = np.empty(len(body))
    bad_fmt = bad_order = 0
    for i, (ln, key) in enumerate(zip(body, expected_keys)):
        f = ln.split("\t")
        if len(f) != ncols:
            problems.append("line %d: %r has %d fields" % (i + 2, ln, len(f)))
            return None, problems
        try:
            k = tuple(int(t) for t in f[:-1])
            v = float(f[-1])
        except ValueError:
            problems.append("line %d: unparsable %r" % (i + 2, ln))
            return None, problems
        if k != key or any(str(int(t)) != t for t in f[:-1]):
            bad_order += 1
            if bad_order <= 3:
                problems.append("line %d: key %s, expected %s" % (i + 2, f[:-1], key))
        # --precision f32: the value must be %.9g of a float32 (this also
        # catches output printed with fewer significant digits)
        if "%.9g" % float(np.float32(v)) != f[-1]:
            bad_fmt += 1
            if bad_fmt <= 3:
                problems.append("line %d: value %r is not %%.9g of a float32" % (i + 2, f[-1]))
        vals[i] = v
    if bad_order > 3:
        problems.append("... %d lines out of order in total" % bad_order)
    if bad_fmt > 3:
        problems.append("... %d badly formatted values in total" % bad_fmt)
    return vals, problems


def compare(label, tool, refv, keys, problems, max_report=4):
    err = np.abs(tool - refv)
    lim = ATOL + RTOL * np.abs(refv)
    bad = np.flatnonzero(err > lim)
    for i in bad[:max_report]:
        problems.append("%s %s: tool %.9g ref %.9g (diff %.3g)"
                        % (label, keys[i], tool[i], refv[i], err[i]))
    if len(bad) > max_report:
        problems.append("%s: %d of %d values differ in total" % (label, len(bad), len(refv)))
    return float(err.max()) if len(err) else 0.0


# ------------------------------------------------------------------ run cases

def run_case(case, tmp, ref_only):
    t0 = time.time()
    problems = []
    if case.text is not None:
        text = case.text
        model = ref.parse_cassandra(text)
    else:
        model = ref.generate_model(**case.gen)
        text = ref.write_cassandra(model, case.form, seed=case.gen["seed"])
        back = ref.parse_cassandra(text)          # writer sanity check
        if not (np.array_equal(back.P, model.P) and np.array_equal(back.R, model.R)):
            problems.append("reference writer/parser round trip failed (reference bug)")
    path = os.path.join(tmp, case.name + ".pomdp")
    out = os.path.join(tmp, case.name + ".mdpm")
    with open(path, "w") as fh:
        fh.write(text)
    n, m = model.n, model.m

    tool = {}
    if not ref_only:
        args = [MDPM, "compile", path, "-o", out] + tool_flags(case.flags) + ["--quiet"]

        def run_tool():
            t = time.time()
            try:
                tool["proc"] = run(args)
            except subprocess.TimeoutExpired:
                tool["proc"] = None
            tool["seconds"] = time.time() - t

        th = threading.Thread(target=run_tool)
        th.start()
    # reference runs while the tool compiles (two cores)
    # without --gamma the tool takes the file's discount: line as gamma
    # (docs/metric.md); read it from the text the tool is given
    gamma = case.flags.get("gamma")
    disc = re.search(r"^discount:\s*(\S+)", text, re.M)
    if gamma is None and disc:
        gamma = float(disc.group(1))
    res = ref.compute_metric(model, gamma=gamma,
                             ground_weight=case.flags.get("ground_weight"),
                             reward_weight=case.flags.get("reward_weight"),
                             ground=case.flags.get("ground") or "hops", tol=1e-7)
    t_ref = res.seconds
    if case.expect_states:
        for (x, y), v in case.expect_states.items():
            if abs(res.d[x, y] - v) > 1e-6:
                problems.append("reference d*(%d,%d)=%.9g, hand value %.9g (reference bug)"
                                % (x, y, res.d[x, y], v))
    info = "n=%d m=%d iters=%d ref %.1fs" % (n, m, res.iterations, t_ref)
    if ref_only:
        return problems, info, time.time() - t0

    th.join()
    proc = tool["proc"]
    if proc is None:
        problems.append("compile timed out after %ds" % TIMEOUT)
        return problems, info, time.time() - t0
    so, se = proc.stdout, proc.stderr
    info += " tool compile %.1fs" % tool["seconds"]
    if proc.returncode != 0 or not os.path.exists(out):
        problems.append("compile exit %d: %s" % (proc.returncode, (se or so).strip()[:500]))
        return problems, info, time.time() - t0
    if so.strip() or se.strip():
        problems.append("--quiet compile printed something: %r" % (so + se)[:200])

    # states
    keys_s = [(x, y) for x in range(n) for y in range(n)]
    p = run([MDPM, "dump", out, "--states"])
    if p.returncode != 0:
        problems.append("dump --states exit %d: %s" % (p.returncode, p.stderr.strip()[:300]))
    else:
        vals, pr = parse_dump(p.stdout, "x\ty\tdist", 3, keys_s)
        problems += ["states: " + s for s in pr]
        if vals is not None:
            refv = np.array([res.d[k] for k in keys_s])
            e = compare("d*", vals, refv, keys_s, problems)
            info += " max|d*-ref|=%.2g" % e
            diag = [vals[i] for i, (x, y) in enumerate(keys_s) if x == y]
            if any(v != 0 for v in diag):
                problems.append("states: nonzero diagonal %s" % [v for v in diag if v != 0][:3])
            if case.expect_states:
                for (x, y), v in case.expect_states.items():
                    tv = vals[x * n + y]
                    if abs(tv - v) > ATOL + RTOL * abs(v):
                        problems.append("hand value d*(%d,%d)=%.9g, tool %.9g" % (x, y, v, tv))
            if case.gen and case.gen.get("bisimilar"):
                # state n-1 is a copy of state 0: d*(0, n-1) = c_g d0(0, n-1)
                want = res.params["c_g"] * res.d0[0, n - 1]
                got = vals[n - 1]
                if abs(got - want) > ATOL:
                    problems.append("bisimilar states 0,%d at %.9g, expected c_g*d0 = %.9g"
                                    % (n - 1, got, want))
    # pairs
    keys_p = list(itertools.product(range(n), range(m), range(n), range(m)))
    p = run([MDPM, "dump", out, "--pairs"])
    if p.returncode != 0:
        problems.append("dump --pairs exit %d: %s" % (p.returncode, p.stderr.strip()[:300]))
    else:
        vals, pr = parse_dump(p.stdout, "x\ta\ty\tb\tdist", 5, keys_p)
        problems += ["pairs: " + s for s in pr]
        if vals is not None:
            refv = res.D.reshape(-1)
            e = compare("D", vals, refv, keys_p, problems)
            info += " max|D-ref|=%.2g" % e
            diag = [vals[i] for i, k in enumerate(keys_p) if k[:2] == k[2:]]
            if any(v != 0 for v in diag):
                problems.append("pairs: nonzero diagonal %s" % [v for v in diag if v != 0][:3])
    return problems, info, time.time() - t0


def run_malformed(name, text, tmp):
    sub = os.path.join(tmp, "bad")
    os.makedirs(sub, exist_ok=True)
    rel = os.path.join("bad", name + ".pomdp")      # path given relative to cwd
    rel_out = os.path.join("bad", name + ".mdpm")
    with open(os.path.join(tmp, rel), "w") as fh:
        fh.write(text)
    problems = []
    p = run([MDPM, "compile", rel, "-o", rel_out, "--precision", "f32", "--tol", "1e-7",
             "--quiet"], cwd=tmp, timeout=60)
    first = p.stderr.split("\n")[0]
    if p.returncode != 2:
        problems.append("exit status %d, expected 2" % p.returncode)
    if not re.match(r"^%s:\d+:\d+: " % re.escape(rel), first):
        problems.append("stderr first line %r does not match '%s:LINE:COL: '" % (first, rel))
    if os.path.exists(os.path.join(tmp, rel_out)):
        problems.append("output file left behind")
    return problems, first


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="CI subset (< 60 s)")
    ap.add_argument("--ref-only", action="store_true", help="reference only, no tool")
    ap.add_argument("--case", help="only cases whose name contains this")
    ap.add_argument("--keep", action="store_true", help="keep the temporary directory")
    a = ap.parse_args()

    t_start = time.time()
    if not a.ref_only and not os.access(MDPM, os.X_OK):
        print("FAIL tool: %s is not an executable (set MDPM)" % MDPM)
        print("0 passed, 1 failed")
        return 1
    tmp = tempfile.mkdtemp(prefix="mdpm-check-")
    npass = nfail = 0
    try:
        cases = [c for c in build_cases() if (c.quick or not a.quick)
                 and (not a.case or a.case in c.name)]
        for c in cases:
            try:
                problems, info, dt = run_case(c, tmp, a.ref_only)
            except Exception as e:          # noqa: BLE001 - report and go on
                problems, info, dt = ["exception: %r" % e], "", 0.0
            ok = not problems
            npass += ok
            nfail += not ok
            print("%s %s (%.1fs) %s" % ("ok  " if ok else "FAIL", c.name, dt, info))
            for s in problems:
                print("     " + s)
            sys.stdout.flush()
        if not a.ref_only:
            for name, text in malformed_cases():
                if a.case and a.case not in "malformed-" + name:
                    continue
                try:
                    problems, first = run_malformed(name, text, tmp)
                except Exception as e:      # noqa: BLE001
                    problems, first = ["exception: %r" % e], ""
                ok = not problems
                npass += ok
                nfail += not ok
                print("%s malformed-%s  [%s]" % ("ok  " if ok else "FAIL", name, first))
                for s in problems:
                    print("     " + s)
                sys.stdout.flush()
    finally:
        if a.keep:
            print("# kept %s" % tmp)
        else:
            shutil.rmtree(tmp, ignore_errors=True)
    print("# total %.1fs" % (time.time() - t_start))
    print("%d passed, %d failed" % (npass, nfail))
    return 1 if nfail else 0


if __name__ == "__main__":
    sys.exit(main())
