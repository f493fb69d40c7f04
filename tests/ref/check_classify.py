#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""End-to-end check of ``mdpm classify`` and ``mdpm query`` against an
independent numpy implementation of Melo & Lopes, Eqs. (5)-(6).

For each bundled model (examples/grid.mdp, examples/fig1.mdp) the metric is
compiled at f32, dumped with ``mdpm dump --pairs``, and for several
demonstration files and (sigma, alpha):

* ``classify``: every state's argmax and probabilities are compared with

      nhat_a(x) = sum_{i,b} exp(-D((x,a),(x_i,b))/sigma) n_b(x_i) + alpha
      pi(x,a)   = nhat_a(x) / sum_b nhat_b(x)

  computed here from the dumped D (argmax ties to the lowest index, and
  ``?`` exactly where two or more actions share the top probability within
  1e-12; probabilities within 1e-7 absolute; every row sums to 1 within 1e-9);
* ``query`` (default, expected error reduction): the state whose answer,
  drawn from the posterior, most reduces sum_y (1 - max_b pi(y,b)),
  recomputed here by adding each answer and classifying from scratch;
* ``query --strategy variance``: the state with the largest summed Dirichlet
  variance sum_a nhat_a (a0 - nhat_a) / (a0^2 (a0 + 1)), ties to the lowest;
  both among the undemonstrated states whose actions are not all at D = 0;
* ``--sigma auto``: the leave-one-out choice is the grid value with the
  largest leave-one-out log-likelihood (ties to the larger sigma), computed
  here by removing each demonstrated occurrence in turn, its
  log-likelihood matches, and the sigma used is the larger of it and twice
  the mean nearest-neighbour d* of the demonstrated states (from the dump),
  halved, when half of the states or more are demonstrated, until every
  strict-majority label is kept;
* ``query --strategy random|biased|permutation``: never a demonstrated
  state while undemonstrated ones remain; the same answer for the same seed;
* the same demonstrations written with state/action names classify exactly
  as with indices; an empty demonstration gives the uniform prior with
  ``?`` everywhere, and is refused (exit 2) with ``--alpha 0``;
* malformed demonstration files exit with status 2, print nothing on
  stdout, and start stderr with ``<path>:<line>:<col>: `` naming the bad line.

Environment: MDPM (the tool; default /work/main/build/tools/mdpm),
MDPM_EXAMPLES (default: ../../examples from here).  Prints ``ok``/``FAIL``
lines and finally ``N passed, M failed``; exits 1 on any failure.
"""

import math
import os
import re
import shutil
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
MDPM = os.environ.get("MDPM", "/work/main/build/tools/mdpm")
if os.sep in MDPM:
    MDPM = os.path.abspath(MDPM)
EXAMPLES = os.environ.get("MDPM_EXAMPLES", os.path.join(HERE, "..", "..", "examples"))
GRID = [1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 0.1, 0.2, 0.5, 1, 2, 5, 10]
PTOL = 1e-7        # absolute, on probabilities
EPS = np.finfo(float).eps
VERBOSE = "-v" in sys.argv[1:]

passed = 0
failed = 0
notes = {"argmax near-ties": 0, "query near-ties": 0, "sigma-auto near-ties": 0}


def ok(name):
    global passed
    passed += 1
    print("ok   " + name)


def bad(name, why):
    global failed
    failed += 1
    print("FAIL " + name + ": " + why)


def run(*args):
    p = subprocess.run([MDPM] + [str(a) for a in args], stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, universal_newlines=True, timeout=120)
    return p.returncode, p.stdout, p.stderr


# ------------------------------------------------------------ reference

class Metric:
    def __init__(self, path):
        rc, out, err = run("dump", path, "--pairs")
        if rc:
            raise RuntimeError("dump failed: " + err)
        lines = out.splitlines()
        if lines[0].split("\t") != ["x", "a", "y", "b", "dist"]:
            raise RuntimeError("unexpected dump header %r" % lines[0])
        rows = [ln.split("\t") for ln in lines[1:]]
        xs = np.array([[int(r[0]), int(r[1]), int(r[2]), int(r[3])] for r in rows])
        self.n = int(xs[:, 0].max()) + 1
        self.m = int(xs[:, 1].max()) + 1
        N = self.n * self.m
        if len(rows) != N * N:
            raise RuntimeError("dump has %d lines, want %d" % (len(rows), N * N))
        # %.9g round-trips binary32: the float32 of the text is the stored value
        vals = np.array([float(np.float32(r[4])) for r in rows])
        D = np.empty((N, N))
        D[xs[:, 0] * self.m + xs[:, 1], xs[:, 2] * self.m + xs[:, 3]] = vals
        if not np.array_equal(D, D.T) or np.any(np.diag(D) != 0):
            raise RuntimeError("dumped D is not symmetric with a zero diagonal")
        self.D = D
        self.N = N
        rc, out, err = run("dump", path, "--states")
        if rc:
            raise RuntimeError("dump --states failed: " + err)
        d = np.zeros((self.n, self.n))
        for ln in out.splitlines()[1:]:
            x, y, v = ln.split("\t")
            d[int(x), int(y)] = float(np.float32(v))
        self.d = d
        # states whose actions are all equivalent: never asked about
        self.absorbing = [all(D[x * self.m + a, x * self.m + b] == 0
                              for a in range(self.m) for b in range(self.m))
                          for x in range(self.n)]
        # nhat is a sum of <= N + 1 non-negative terms, each kernel good to
        # 2 eps: two sums closer than this (relative) may be ordered either
        # way by rounding alone
        self.tie = (2 * N + 8) * EPS

    def nhat(self, counts, sigma, alpha):
        """(n, m) array of nhat_a(x) for a count vector over pairs."""
        K = np.exp(-self.D / sigma)
        return (K @ counts).reshape(self.n, self.m) + alpha

    def loo(self, counts, sigma, alpha):
        ll = 0.0
        for p in np.nonzero(counts)[0]:
            c = counts.copy()
            c[p] -= 1
            x, a = divmod(int(p), self.m)
            K = np.exp(-self.D[x * self.m:(x + 1) * self.m, :] / sigma)
            nh = K @ c + alpha
            ll += counts[p] * math.log(nh[a] / nh.sum())
        return ll


def floor_of(met, counts):
    """Twice the mean nearest-neighbour d* of the demonstrated states."""
    shown = sorted({int(p) // met.m for p in np.nonzero(counts)[0]})
    if len(shown) < 2:
        return 0.0
    nn = [min(met.d[x, y] for y in shown if y != x) for x in shown]
    return 2 * sum(nn) / len(nn)


def rule_of(met, counts, loo, fl, alpha):
    """max(loo, floor); with half of the states or more demonstrated, halved
    until no action is more probable than any strict-majority label."""
    c = counts.reshape(met.n, met.m)
    shown = [x for x in range(met.n) if c[x].sum() > 0]
    f = max(loo, fl)
    if 2 * len(shown) < met.n:
        return f
    while f > GRID[0]:
        pi = post(met.nhat(counts, f, alpha))
        keeps = True
        for x in shown:
            top = c[x].max()
            if (c[x] == top).sum() > 1:
                continue
            b = int(c[x].argmax())
            if any(pi[x, a] > pi[x, b] + 1e-12 for a in range(met.m)):
                keeps = False
                break
        if keeps:
            return f
        f /= 2
    return loo


def eligible(met, counts):
    shown = {int(p) // met.m for p in np.nonzero(counts)[0]}
    info = [x for x in range(met.n) if not met.absorbing[x]]
    left = [x for x in info if x not in shown]
    return left if left else (info if info else list(range(met.n)))


def post(nh):
    tot = nh.sum(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        pi = np.where(tot > 0, nh / np.where(tot > 0, tot, 1), 1.0 / nh.shape[1])
    return pi


def eer(met, counts, sigma, alpha):
    """Expected error reduction of every eligible state (NaN elsewhere)."""
    def err(c):
        return float((1 - post(met.nhat(c, sigma, alpha)).max(axis=1)).sum())
    pi = post(met.nhat(counts, sigma, alpha))
    base = err(counts)
    sc = np.full(met.n, np.nan)
    for x in eligible(met, counts):
        e = 0.0
        for a in range(met.m):
            if pi[x, a] > 0:
                c = counts.copy()
                c[x * met.m + a] += 1
                e += pi[x, a] * err(c)
        sc[x] = base - e
    return sc


def variance(nh):
    """Summed Dirichlet variance per row; a0 - nhat_a summed directly."""
    m = nh.shape[1]
    a0 = nh.sum(axis=1)
    rest = np.empty_like(nh)
    for a in range(m):   # the complement summed directly: no cancellation
        rest[:, a] = nh[:, [b for b in range(m) if b != a]].sum(axis=1)
    return (nh * rest).sum(axis=1) / (a0 ** 2 * (a0 + 1))


def pick(values, rtol):
    """(lowest index of the maximum, set of indices within rtol of it)."""
    mx = values.max()
    near = [i for i, v in enumerate(values) if v >= mx - rtol * abs(mx)]
    return near[0], near


def sigma_choice(met, counts, alpha):
    lls = [met.loo(counts, s, alpha) for s in GRID]
    best = max(lls)
    # each of the K log terms is good to about met.tie: closer totals are
    # ties that rounding alone may order either way
    tol = counts.sum() * met.tie * 4
    near = [g for g, l in enumerate(lls) if l >= best - tol]
    return near[-1], near, lls    # ties to the larger sigma


# ---------------------------------------------------------------- checks

def parse_classify(out, met):
    lines = out.splitlines()
    head = lines[0].split("\t")
    if len(head) != met.m + 2 or head[0] != "state":
        raise ValueError("header %r" % lines[0])
    if len(lines) != met.n + 1:
        raise ValueError("%d lines, want %d" % (len(lines), met.n + 1))
    arg = np.empty(met.n, dtype=int)
    pi = np.empty((met.n, met.m))
    for x, ln in enumerate(lines[1:]):
        f = ln.split("\t")
        if len(f) != met.m + 2 or int(f[0]) != x:
            raise ValueError("line %r" % ln)
        arg[x] = -1 if f[1] == "?" else int(f[1])
        pi[x] = [float(v) for v in f[2:]]
    return arg, pi


def check_classify(name, met, counts, sigma, alpha, out):
    try:
        arg, pi = parse_classify(out, met)
    except (ValueError, IndexError) as e:
        bad(name, "unparsable output: %s" % e)
        return None
    nh = met.nhat(counts, sigma, alpha)
    want_pi = nh / nh.sum(axis=1, keepdims=True)
    why = []
    rows = np.abs(pi.sum(axis=1) - 1).max()
    if rows > 1e-9:
        why.append("a row sums to 1 %+.3g" % rows)
    for x in range(met.n):
        first, near = pick(nh[x], met.tie)
        srt = np.sort(want_pi[x])[::-1]
        gap = srt[0] - srt[1] if met.m > 1 else 1.0
        # a tie whose top actions are one action in effect at x (D = 0
        # between the first and each other) prints the first, not '?'
        top = [a for a in range(met.m) if want_pi[x, a] >= srt[0] - 1e-12]
        one = all(met.D[x * met.m + top[0], x * met.m + a] == 0 for a in top)
        if arg[x] == -1:
            if gap > 1e-12 + 1e-14:
                why.append("state %d: '?' but the top is %.3g ahead" % (x, gap))
            if one and len(top) > 1 and gap < 1e-12 - 1e-14:
                why.append("state %d: '?' but its top actions are one in effect" % x)
            continue
        if gap < 1e-12 - 1e-14 and not one:
            why.append("state %d: action %d but a tie (gap %.3g)" % (x, arg[x], gap))
        if gap < 1e-12 - 1e-14 and one and arg[x] != top[0]:
            why.append("state %d: action %d, want the first of a tie in effect, %d" % (x, arg[x], top[0]))
        if arg[x] != first:
            if arg[x] in near:
                notes["argmax near-ties"] += 1
                if VERBOSE:
                    print("     near-tie at state %d: tool %d, here %d, nhat %r" %
                          (x, arg[x], first, list(nh[x])))
            else:
                why.append("state %d: argmax %d, want %d (nhat %s)" % (x, arg[x], first, nh[x]))
    err = np.abs(pi - want_pi).max()
    if err > PTOL:
        x, a = np.unravel_index(np.abs(pi - want_pi).argmax(), pi.shape)
        why.append("pi(%d,%d) = %.9g, want %.9g" % (x, a, pi[x, a], want_pi[x, a]))
    if why:
        bad(name, "; ".join(why[:3]))
    else:
        ok(name + " (max |dpi| %.1e)" % err)
    return pi


def query_state(name, mpath, dpath, *args):
    """The state `mdpm query` prints, or None after reporting why not."""
    rc, out, err = run("query", mpath, dpath, *args)
    if rc != 0:
        bad(name, "exit %d: %s" % (rc, err.strip()))
        return None
    try:
        return int(out.strip())
    except ValueError:
        bad(name, "output %r" % out)
        return None


def check_eer(name, met, mpath, dpath, counts, sigma, alpha):
    q = query_state(name, mpath, dpath, "--sigma", repr(sigma), "--alpha", repr(alpha))
    if q is None:
        return
    sc = eer(met, counts, sigma, alpha)
    best = np.nanmax(sc)
    if not 0 <= q < met.n or np.isnan(sc[q]):
        bad(name, "query %d is not eligible (demonstrated or absorbing)" % q)
    elif sc[q] >= best - 1e-9 * (1 + abs(best)):
        ok(name + " (state %d)" % q)
    else:
        bad(name, "query %d (eer %.12g), want %d (eer %.12g)" % (q, sc[q], int(np.nanargmax(sc)), best))


def check_query(name, met, mpath, dpath, counts, sigma, alpha):
    q = query_state(name, mpath, dpath, "--strategy", "variance", "--sigma", repr(sigma),
                    "--alpha", repr(alpha))
    if q is None:
        return
    nh = met.nhat(counts, sigma, alpha)
    var = variance(nh)
    out_of = [x for x in range(met.n) if x not in eligible(met, counts)]
    var[out_of] = -1.0
    # the library uses (1 - sum pi^2)/(a0 + 1): good to ~m eps/(a0 + 1) absolutely
    slack = met.tie * var + 8 * met.m * EPS / (nh.sum(axis=1) + 1)
    first, _ = pick(var, met.tie)
    if q == first:
        ok(name + " (state %d)" % q)
    elif 0 <= q < met.n and var[q] + slack[q] >= var[first] - slack[first]:
        notes["query near-ties"] += 1
        ok(name + " (state %d, near-tie with %d)" % (q, first))
    else:
        bad(name, "query %d (var %.17g), want %d (var %.17g)" %
            (q, var[q] if 0 <= q < met.n else float("nan"), first, var[first]))


AUTO_RE = re.compile(r"sigma auto = (\S+) \(")
LOO_RE = re.compile(r"(?:chose (\S+), )?log-likelihood ([^;)\s]+)")


def check_auto(name, met, mpath, dpath, counts, alpha):
    rc, out, err = run("classify", mpath, dpath, "--sigma", "auto", "--alpha", repr(alpha))
    mt = AUTO_RE.search(err)
    ml = LOO_RE.search(err)
    if rc != 0 or not mt or not ml:
        bad(name, "exit %d, stderr %r" % (rc, err))
        return
    used, got_ll = float(mt.group(1)), float(ml.group(2))
    got_s = float(ml.group(1)) if ml.group(1) else used
    g, near, lls = sigma_choice(met, counts, alpha)
    gi = [i for i, s in enumerate(GRID) if abs(s - got_s) <= 1e-6 * s]
    fl = floor_of(met, counts)
    want_used = rule_of(met, counts, got_s, fl, alpha)
    why = []
    if abs(used - want_used) > 1e-9 * used:
        why.append("sigma used %.17g, want %.17g (loo %g, floor %.17g)" % (used, want_used, got_s, fl))
    if not gi:
        why.append("sigma %g is not on the grid" % got_s)
    elif gi[0] != g:
        if gi[0] in near:
            notes["sigma-auto near-ties"] += 1
            if VERBOSE:
                print("     near-tie: tool sigma %g, here %g, ll %r" %
                      (got_s, GRID[g], [lls[i] for i in near]))
        else:
            why.append("sigma auto %g, want %g (ll %s)" %
                       (got_s, GRID[g], ", ".join("%.6g" % l for l in lls)))
    if abs(got_ll - lls[g]) > 1e-5 * abs(lls[g]) + 1e-12:
        why.append("ll %.6g, want %.6g" % (got_ll, lls[g]))
    if why:
        bad(name, "; ".join(why))
        return
    ok(name + " (sigma %.6g: loo %g, floor %.6g, ll %.6g)" % (used, got_s, fl, got_ll))
    # the classification printed with auto is the one at the chosen sigma
    check_classify(name + " output", met, counts, used, alpha, out)
    rc2, out2, _ = run("classify", mpath, dpath, "--sigma", mt.group(1), "--alpha",
                       repr(alpha))
    if rc2 != 0 or out2 != out:
        bad(name + " = explicit sigma", "output differs from --sigma %s" % mt.group(1))
    else:
        ok(name + " = explicit sigma")
    # query prints the same choice
    rc3, _, err3 = run("query", mpath, dpath, "--sigma", "auto", "--alpha", repr(alpha))
    m3 = AUTO_RE.search(err3)
    if rc3 != 0 or not m3 or float(m3.group(1)) != used:
        bad(name + " (query)", "exit %d, stderr %r" % (rc3, err3))
    else:
        ok(name + " (query)")


def check_strategies(name, met, mpath, dpath, pairs):
    """random/biased/permutation: never a demonstrated state while others
    remain, and the same answer for the same seed."""
    shown = {x for x, _ in pairs}
    why = []
    for strat in ("random", "biased", "permutation"):
        for seed in (1, 2, 3, 12345):
            got = []
            for _ in range(2):
                rc, out, err = run("query", mpath, dpath, "--strategy", strat, "--seed", seed,
                                   "--sigma", "0.2", "--alpha", "0.01")
                if rc != 0:
                    why.append("%s seed %d: exit %d %s" % (strat, seed, rc, err.strip()))
                    break
                got.append(int(out.strip()))
            if len(got) == 2:
                if got[0] != got[1]:
                    why.append("%s seed %d: %d then %d" % (strat, seed, got[0], got[1]))
                if not 0 <= got[0] < met.n:
                    why.append("%s seed %d: state %d" % (strat, seed, got[0]))
                elif got[0] not in eligible(met, counts_of(met, pairs)):
                    why.append("%s seed %d: demonstrated state %d" % (strat, seed, got[0]))
    if why:
        bad(name, "; ".join(why[:3]))
    else:
        ok(name)


def write_demo(tmp, fname, pairs, met_names=None):
    """pairs: list of (state, action) ints; met_names: (states, actions) to
    write names instead of indices.  Always a comment and a blank line."""
    path = os.path.join(tmp, fname)
    with open(path, "w") as f:
        f.write("# demonstration %s\n\n" % fname)
        for k, (x, a) in enumerate(pairs):
            if met_names:
                f.write("%s %s\n" % (met_names[0][x], met_names[1][a]))
            else:
                f.write("%d\t%d\n" % (x, a) if k % 2 else "%d %d\n" % (x, a))
            if k == 1:
                f.write("  # an indented comment\n\n")
    return path


def counts_of(met, pairs):
    c = np.zeros(met.N)
    for x, a in pairs:
        c[x * met.m + a] += 1
    return c


def check_model(tmp, label, model, names, demos, sigmas, alphas, auto_alphas):
    mpath = os.path.join(tmp, label + ".mdpm")
    rc, _, err = run("compile", model, "-o", mpath, "--precision", "f32", "--quiet")
    if rc != 0:
        bad(label + " compile", err.strip())
        return
    try:
        met = Metric(mpath)
    except RuntimeError as e:
        bad(label + " dump", str(e))
        return
    ok("%s compile + dump (n=%d, m=%d)" % (label, met.n, met.m))
    outputs = {}
    for dname, pairs in demos.items():
        dpath = write_demo(tmp, "%s-%s.demo" % (label, dname), pairs)
        counts = counts_of(met, pairs)
        for s in sigmas:
            for a in alphas:
                name = "%s classify %s sigma=%g alpha=%g" % (label, dname, s, a)
                rc, out, err = run("classify", mpath, dpath, "--sigma", repr(s), "--alpha", repr(a))
                if not pairs and a == 0:
                    if rc == 2 and not out:
                        ok(name + " refused")
                    else:
                        bad(name, "exit %d, want 2 (empty demo, alpha 0)" % rc)
                    rc, out, err = run("query", mpath, dpath, "--sigma", repr(s), "--alpha", "0")
                    if rc == 2 and not out:
                        ok(name.replace("classify", "query") + " refused")
                    else:
                        bad(name.replace("classify", "query"), "exit %d, want 2" % rc)
                    continue
                if rc != 0:
                    bad(name, "exit %d: %s" % (rc, err.strip()))
                    continue
                outputs[(dname, s, a)] = out
                pi = check_classify(name, met, counts, s, a, out)
                if not pairs and pi is not None:
                    if np.all(np.abs(pi - 1.0 / met.m) <= 1e-9):
                        arg, _ = parse_classify(out, met)
                        # '?' except where every action is one in effect (D = 0)
                        want = np.array([0 if all(met.D[x * met.m, x * met.m + a] == 0
                                                  for a in range(met.m)) else -1
                                         for x in range(met.n)])
                        if np.all(arg == want):
                            ok(name + " uniform, '?' everywhere but at one-action states")
                        else:
                            bad(name, "empty demo: not '?' everywhere")
                    else:
                        bad(name, "empty demo: pi not uniform")
                check_query("%s query %s sigma=%g alpha=%g" % (label, dname, s, a),
                            met, mpath, dpath, counts, s, a)
                check_eer("%s query eer %s sigma=%g alpha=%g" % (label, dname, s, a),
                          met, mpath, dpath, counts, s, a)
        if pairs:
            check_strategies("%s query strategies %s" % (label, dname), met, mpath, dpath,
                             pairs)
            for a in auto_alphas:
                check_auto("%s sigma auto %s alpha=%g" % (label, dname, a), met, mpath, dpath,
                           counts, a)
    # the same demonstrations written with names classify identically
    if names:
        for dname, pairs in demos.items():
            if not pairs:
                continue
            dpath = write_demo(tmp, "%s-%s-names.demo" % (label, dname), pairs, names)
            s, a = sigmas[0], alphas[-1]
            rc, out, err = run("classify", mpath, dpath, "--sigma", repr(s), "--alpha", repr(a))
            if rc == 0 and out == outputs.get((dname, s, a)):
                ok("%s classify %s by name" % (label, dname))
            else:
                bad("%s classify %s by name" % (label, dname), "exit %d %s" % (rc, err.strip()))
    return met, mpath


def check_malformed(tmp, mpath, label, cases):
    for cname, body, line in cases:
        path = os.path.join(tmp, "bad-%s-%s.demo" % (label, cname))
        with open(path, "w") as f:
            f.write(body)
        for cmd in ("classify", "query"):
            name = "%s %s malformed: %s" % (label, cmd, cname)
            rc, out, err = run(cmd, mpath, path, "--sigma", "0.5", "--alpha", "0.01")
            first = err.splitlines()[0] if err else ""
            mt = re.match(re.escape(path) + r":(\d+):(\d+): ", first)
            why = []
            if rc != 2:
                why.append("exit %d, want 2" % rc)
            if out:
                why.append("stdout not empty")
            if not mt:
                why.append("stderr %r" % first)
            elif int(mt.group(1)) != line:
                why.append("line %s, want %d" % (mt.group(1), line))
            if why:
                bad(name, "; ".join(why))
            else:
                ok(name + " (%s)" % first[len(path):])


def main():
    if not os.path.exists(MDPM):
        print("FAIL: no mdpm binary at %s (set MDPM)" % MDPM)
        print("0 passed, 1 failed")
        return 1
    tmp = tempfile.mkdtemp(prefix="mdpm-classify-")
    try:
        grid_names = (["r%dc%d" % (i // 4, i % 4) for i in range(16)],
                      ["north", "south", "east", "west"])
        N_, S_, E_, W_ = 0, 1, 2, 3
        # toward the bottom-right goal: east along the rows, south at the end
        policy = [E_ if i % 4 < 3 else S_ for i in range(16)]
        grid_demos = {
            "sparse": [(0, S_), (0, S_), (1, E_), (5, S_), (10, E_), (10, E_), (10, E_), (15, N_)],
            "one": [(6, W_)],
            "empty": [],
            "full": [(x, policy[x]) for x in range(16)] + [(3, S_), (7, S_), (12, E_), (9, N_)],
            "conflict": [(4, N_), (4, S_), (4, N_), (11, W_), (11, E_)],
        }
        check_model(tmp, "grid", os.path.join(EXAMPLES, "grid.mdp"), grid_names, grid_demos,
                    sigmas=[0.01, 0.1, 0.5, 2.0], alphas=[0.0, 1e-3, 0.5],
                    auto_alphas=[1e-3, 0.1])
        fig_names = (["s1", "s2", "s3"], ["a", "b", "c"])
        fig_demos = {
            "c-at-s1": [(0, 2)],
            "mixed": [(0, 0), (0, 0), (2, 1), (1, 2)],
            "empty": [],
        }
        res = check_model(tmp, "fig1", os.path.join(EXAMPLES, "fig1.mdp"), fig_names, fig_demos,
                          sigmas=[0.05, 0.3, 1.0, 5.0], alphas=[0.0, 1e-3, 0.25],
                          auto_alphas=[1e-3, 0.1])
        grid_metric = os.path.join(tmp, "grid.mdpm")
        head = "# header comment\n\n0 south\n"
        check_malformed(tmp, grid_metric, "grid", [
            ("unknown action name", head + "r1c1 jump\n", 4),
            ("unknown state name", head + "r9c9 north\n", 4),
            ("state index out of range", head + "16 0\n", 4),
            ("action index out of range", head + "\n3 4\n", 5),
            ("three fields", head + "0 1 2\n", 4),
            ("one field", head + "5 1\n7\n", 5),
        ])
        if res:
            check_malformed(tmp, res[1], "fig1", [
                ("unknown action name", "# c\n\ns1 d\n", 3),
                ("one field", "s1\n", 1),
            ])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print("notes: " + ", ".join("%s %d" % kv for kv in notes.items()))
    print("%d passed, %d failed" % (passed, failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
