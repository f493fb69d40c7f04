#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Independent reference implementation of the mdpm state / state-action metric.

Written from the specification in the project issue only (no C source was
consulted).  The definitions implemented here, verbatim in substance:

Ground distance d0 on states (symmetric, values in [0,1], d0(x,x) = 0):

* ``hops`` (default): shortest-path length in the *undirected* support graph
  (edge x--y when P(x,a,y) > 0 for some a, either direction), divided by the
  graph's largest finite distance (1 if that is 0); unreachable pairs -> 1.
* ``zero-one``: 1 for x != y.

One-step distance between state-action pairs, for a state metric d::

    delta_d((x,a),(y,b)) = c_r |r(x,a) - r(y,b)| + c_g d0(x,y)
                           + gamma K_d(P(x,a,.), P(y,b,.))

where r(x,a) = sum_y P(x,a,y) R(a,x,y) is the expected reward and K_d is the
Kantorovich (earth mover's) distance with cost d: the optimal transport cost
min sum d(u,v) lambda(u,v) over couplings lambda of the two distributions,
solved as a linear program (scipy.optimize.linprog, method="highs").

The state metric is the fixed point of::

    F(d)(x,y) = Hausdorff_{delta_d}({x} x A, {y} x A)
              = max( max_a min_b delta_d, max_b min_a delta_d ),  F(d)(x,x) = 0

iterated from d0 (d_1 = F(d0), ...).  For gamma < 1 the iteration stops when
||d_{n+1} - d_n||_inf <= tol (1 - gamma) / gamma.  The outputs are d* (the
last iterate) and the pair metric D = delta_{d*} over every pair of
state-action pairs (D((x,a),(x,a)) = 0).

Tool flag defaults mirrored here: gamma 0.9, c_g = 1 - gamma, c_r = 0,
ground ``hops``.  Rows of P are renormalised to sum to exactly 1 (p / sum p)
before anything else, as the tool does.

The module also holds a seeded random-MDP generator, a writer for Cassandra's
POMDP file format in MDP mode (no observations) in several syntactic forms,
and a small parser for the subset the writer emits (used to check the writer
round-trips, and by the ``metric`` sub-command).

Command line::

    mdpm_ref.py --selftest
    mdpm_ref.py gen --seed S --states N --actions M --form FORM [--bisimilar]
    mdpm_ref.py metric FILE [--gamma G] [--ground-weight W] [--reward-weight W]
                            [--ground hops|zero-one] [--tol T] (--states|--pairs)

``metric`` prints the same tab-separated layout as ``mdpm dump``.
"""

import argparse
import itertools
import math
import re
import sys
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.optimize import linprog, linear_sum_assignment

# HiGHS tolerances.  The defaults (1e-7) would already be good enough for the
# 1e-5 comparison; tighter ones keep the reference well clear of the tolerance.
_HIGHS_OPTIONS = {
    "primal_feasibility_tolerance": 1e-10,
    "dual_feasibility_tolerance": 1e-10,
}

DEFAULT_GAMMA = 0.9


# --------------------------------------------------------------------------
# Model
# --------------------------------------------------------------------------

@dataclass
class Model:
    """A finite MDP.

    P[a, x, y] = P(x, a, y) (transition probability), R[a, x, y] = R(a, x, y)
    (reward of the transition x --a--> y).  State/action names are optional
    (None means the file uses numeric indices).  ``r_base`` is only used by
    the ``mixed`` writer form: R[:, x, :] defaults to r_base[x], written as a
    wildcard line, with the differing entries written as overrides.
    """

    P: np.ndarray
    R: np.ndarray
    state_names: list = None
    action_names: list = None
    r_base: np.ndarray = None
    uniform_rows: set = field(default_factory=set)   # {(a, x)} rows that are 1/n
    note: str = ""

    @property
    def n(self):
        return self.P.shape[1]

    @property
    def m(self):
        return self.P.shape[0]


def normalized_P(P):
    """Rows of P renormalised to sum to 1 (p / sum(p)), as the tool does."""
    s = P.sum(axis=2, keepdims=True)
    return P / s


def expected_reward(P, R):
    """r(x,a) = sum_y P(x,a,y) R(a,x,y), returned as an (n, m) array [x, a]."""
    return np.einsum("axy,axy->xa", P, R)


# --------------------------------------------------------------------------
# Ground distances
# --------------------------------------------------------------------------

def hops_ground(P):
    """``hops`` ground distance.

    Shortest-path length (BFS) in the undirected support graph, edge x--y
    when P(x,a,y) > 0 for some a in either direction, divided by the largest
    finite distance (1 if that is 0); unreachable pairs get 1; diagonal 0.
    """
    m, n, _ = P.shape
    adj = [set() for _ in range(n)]
    support = (P > 0).any(axis=0)
    for x in range(n):
        for y in range(n):
            if x != y and support[x, y]:
                adj[x].add(y)
                adj[y].add(x)
    hop = np.full((n, n), np.inf)
    for s in range(n):
        hop[s, s] = 0
        q = deque([s])
        while q:
            u = q.popleft()
            for v in adj[u]:
                if hop[s, v] == np.inf:
                    hop[s, v] = hop[s, u] + 1
                    q.append(v)
    finite = hop[np.isfinite(hop)]
    L = finite.max() if finite.size else 0.0
    if L == 0:
        L = 1.0
    d0 = np.where(np.isfinite(hop), hop / L, 1.0)
    np.fill_diagonal(d0, 0.0)
    return d0


def zero_one_ground(n):
    """``zero-one`` ground distance: 1 for x != y, 0 on the diagonal."""
    d0 = np.ones((n, n))
    np.fill_diagonal(d0, 0.0)
    return d0


# --------------------------------------------------------------------------
# Kantorovich distance
# --------------------------------------------------------------------------

def kantorovich_lp(p, q, d):
    """Plain LP: min sum_{u,v} d(u,v) lam(u,v) s.t. lam 1 = p, lam^T 1 = q,
    lam >= 0, over the full len(p) x len(q) coupling (no shortcuts).  Used by the
    self-test as the ground truth for the faster variants."""
    s, t = len(p), len(q)                            # d is s x t
    A_rows = np.kron(np.eye(s), np.ones((1, t)))     # sum_v lam(u, v) = p(u)
    A_cols = np.kron(np.ones((1, s)), np.eye(t))     # sum_u lam(u, v) = q(v)
    A = np.vstack([A_rows, A_cols[:-1]])             # one constraint is redundant
    b = np.concatenate([p, q[:-1]])
    res = linprog(d.ravel(), A_eq=A, b_eq=b, bounds=(0, None), method="highs",
                  options=_HIGHS_OPTIONS)
    if res.status != 0:
        raise RuntimeError("Kantorovich LP failed: " + res.message)
    return float(res.fun)


def kantorovich(p, q, d):
    """Kantorovich distance K_d(p, q) with exact shortcuts.

    * identical distributions -> 0;
    * p = delta_u and q = delta_v -> d(u, v);
    * one side a point mass delta_u -> sum_v q(v) d(u, v) (the only coupling
      is the product one);
    * otherwise an LP restricted to supp(p) x supp(q) (no mass can move
      outside the supports, so this is exact).
    """
    if np.array_equal(p, q):
        return 0.0
    S = np.flatnonzero(p > 0)
    T = np.flatnonzero(q > 0)
    if len(S) == 1:
        return float(q[T] @ d[S[0], T])
    if len(T) == 1:
        return float(p[S] @ d[S, T[0]])
    return kantorovich_lp(p[S], q[T], d[np.ix_(S, T)])


class KantorovichBatch:
    """K_d(p_i, p_j) for a fixed list of distribution pairs, for any cost d.

    The supports never change between iterations, so the LP structure is
    built once.  All non-trivial transport problems are stacked into one
    block-diagonal LP (the blocks share no variable or constraint, so an
    optimum of the sum is an optimum of every block, and each block's cost
    is read back from the solution).  Trivial pairs use the exact shortcuts
    of :func:`kantorovich`.
    """

    def __init__(self, dists, pairs):
        self.pairs = list(pairs)
        self.npairs = len(self.pairs)
        self.zero = []                       # pair indices with K = 0
        self.dirac = []                      # (k, u, v): K = d(u, v)
        self.half = []                       # (k, u, T, w): K = sum_t w d(u, t)
        lp_blocks = []                       # (k, S, T, p_S, q_T)
        for k, (i, j) in enumerate(self.pairs):
            p, q = dists[i], dists[j]
            if np.array_equal(p, q):
                self.zero.append(k)
                continue
            S = np.flatnonzero(p > 0)
            T = np.flatnonzero(q > 0)
            if len(S) == 1 and len(T) == 1:
                self.dirac.append((k, S[0], T[0]))
            elif len(S) == 1:                           # sum_t q(t) d(u, t)
                self.half.append((k, np.full(len(T), S[0]), T, q[T]))
            elif len(T) == 1:                           # sum_s p(s) d(s, v)
                self.half.append((k, S, np.full(len(S), T[0]), p[S]))
            else:
                lp_blocks.append((k, S, T, p[S], q[T]))
        self.lp_k = np.array([blk[0] for blk in lp_blocks], dtype=int)
        # Stack the LP blocks.
        rows, cols, b = [], [], []
        var_u, var_v, offsets = [], [], []
        nvar = ncon = 0
        for (_, S, T, pS, qT) in lp_blocks:
            s, t = len(S), len(T)
            offsets.append(nvar)
            for a in range(s):                          # row sums = p
                for c in range(t):
                    rows.append(ncon + a)
                    cols.append(nvar + a * t + c)
            b.extend(pS)
            for c in range(t - 1):                      # column sums = q
                for a in range(s):                      # (last one implied)
                    rows.append(ncon + s + c)
                    cols.append(nvar + a * t + c)
            b.extend(qT[:-1])
            var_u.extend(np.repeat(S, t))
            var_v.extend(np.tile(T, s))
            nvar += s * t
            ncon += s + t - 1
        self.nvar = nvar
        self.offsets = np.array(offsets, dtype=int)
        self.var_u = np.array(var_u, dtype=int)
        self.var_v = np.array(var_v, dtype=int)
        if nvar:
            self.A = sp.csr_matrix((np.ones(len(rows)), (rows, cols)),
                                   shape=(ncon, nvar))
            self.b = np.array(b)
        self.lp_calls = 0

    def solve(self, d):
        out = np.zeros(self.npairs)
        for k, u, v in self.dirac:
            out[k] = d[u, v]
        for k, rows, cols, w in self.half:
            out[k] = w @ d[rows, cols]
        if self.nvar:
            c = d[self.var_u, self.var_v]
            res = linprog(c, A_eq=self.A, b_eq=self.b, bounds=(0, None),
                          method="highs", options=_HIGHS_OPTIONS)
            self.lp_calls += 1
            if res.status != 0:
                raise RuntimeError("batched Kantorovich LP failed: " + res.message)
            out[self.lp_k] = np.add.reduceat(c * res.x, self.offsets)
        return out


# --------------------------------------------------------------------------
# The metric
# --------------------------------------------------------------------------

@dataclass
class MetricResult:
    d0: np.ndarray          # (n, n) ground distance
    d: np.ndarray           # (n, n) d*, the last iterate
    D: np.ndarray           # (n, m, n, m) pair metric delta_{d*}
    r: np.ndarray           # (n, m) expected rewards
    iterations: int
    last_diff: float
    seconds: float
    params: dict


def resolve_params(gamma=None, ground_weight=None, reward_weight=None,
                   ground="hops", tol=1e-7):
    """Apply the tool's flag defaults: gamma 0.9, c_g = 1 - gamma, c_r = 0."""
    g = DEFAULT_GAMMA if gamma is None else float(gamma)
    return dict(gamma=g,
                c_g=(1.0 - g) if ground_weight is None else float(ground_weight),
                c_r=0.0 if reward_weight is None else float(reward_weight),
                ground=ground, tol=float(tol))


def compute_metric(model, gamma=None, ground_weight=None, reward_weight=None,
                   ground="hops", tol=1e-7, max_iter=100000, batch=True):
    """Compute d* and D for ``model`` following the definitions above.

    ``batch=False`` solves every Kantorovich problem with its own LP
    (slow; used by the self-test to validate the batched path).
    """
    t0 = time.time()
    prm = resolve_params(gamma, ground_weight, reward_weight, ground, tol)
    gam, c_g, c_r = prm["gamma"], prm["c_g"], prm["c_r"]
    P = normalized_P(model.P)
    m, n, _ = P.shape
    r = expected_reward(P, model.R)                         # [x, a]
    if ground == "hops":
        d0 = hops_ground(P)
    elif ground == "zero-one":
        d0 = zero_one_ground(n)
    else:
        raise ValueError("unknown ground " + ground)

    # Distinct next-state distributions; dist_id[x, a] indexes them.
    dists, dist_id, seen = [], np.zeros((n, m), dtype=int), {}
    for x in range(n):
        for a in range(m):
            key = P[a, x].tobytes()
            if key not in seen:
                seen[key] = len(dists)
                dists.append(P[a, x].copy())
            dist_id[x, a] = seen[key]
    U = len(dists)
    pairs = [(i, j) for i in range(U) for j in range(i + 1, U)]
    kb = KantorovichBatch(dists, pairs) if batch else None

    def K_matrix(d):
        """(U, U) symmetric matrix of K_d between distinct distributions."""
        if batch:
            vals = kb.solve(d)
        else:
            vals = np.array([kantorovich(dists[i], dists[j], d) for i, j in pairs])
        K = np.zeros((U, U))
        if pairs:
            iu = np.array(pairs)
            K[iu[:, 0], iu[:, 1]] = vals
            K[iu[:, 1], iu[:, 0]] = vals
        return K

    rdiff = np.abs(r[:, :, None, None] - r[None, None, :, :])    # [x,a,y,b]
    ground_term = c_g * d0[:, None, :, None]

    def delta(d):
        K = K_matrix(d)
        Kxy = K[dist_id[:, :, None, None], dist_id[None, None, :, :]]
        return c_r * rdiff + ground_term + gam * Kxy

    def F(d):
        dl = delta(d)
        h1 = dl.min(axis=3).max(axis=1)        # max_a min_b
        h2 = dl.min(axis=1).max(axis=2)        # max_b min_a
        out = np.maximum(h1, h2)
        np.fill_diagonal(out, 0.0)
        return out

    d = d0.copy()
    it, diff = 0, float("inf")
    if gam == 0:
        d, it, diff = F(d), 1, 0.0
    else:
        thr = tol * (1 - gam) / gam if gam < 1 else tol
        while it < max_iter:
            dn = F(d)
            diff = float(np.max(np.abs(dn - d)))
            d = dn
            it += 1
            if diff <= thr:
                break
    D = delta(d)
    return MetricResult(d0=d0, d=d, D=D, r=r, iterations=it, last_diff=diff,
                        seconds=time.time() - t0, params=prm)


# --------------------------------------------------------------------------
# Random models
# --------------------------------------------------------------------------

STATE_WORDS = ["hall", "kitchen", "attic", "cellar", "porch", "garage", "den",
               "study", "lobby", "vault", "tower", "bridge", "dock", "yard",
               "atrium", "gallery"]
ACTION_WORDS = ["north", "south", "east", "west", "wait"]


def _nice(v, lo=1e-3):
    """Keep |v| >= lo so repr() never switches to exponent notation."""
    return v if abs(v) >= lo else math.copysign(lo, v if v else 1.0)


def generate_model(seed, n, m, rewards=True, bisimilar=False, names=False,
                   mixed=False, n_uniform=2):
    """Seeded random MDP (numpy Generator).

    Each (x,a) row reaches a random subset of 20-60% of the states with random
    probabilities; some rows are point masses (at least two, one pair of them
    pointing to the same state), some rows are exact copies of other rows
    (identical distributions).  ``bisimilar`` makes the last state an exact
    copy (transitions and rewards) of state 0.  ``mixed`` (for the writer's
    ``mixed`` form) adds ``n_uniform`` uniform rows and wildcard-structured
    rewards.  Rewards R(a,x,y) lie in [-1, 1].
    """
    rng = np.random.default_rng(seed)
    P = np.zeros((m, n, n))
    lo, hi = max(1, math.ceil(0.2 * n)), max(2, math.floor(0.6 * n))
    filled = []
    for x in range(n):
        for a in range(m):
            u = rng.random()
            if u < 0.15:
                P[a, x, rng.integers(n)] = 1.0
            elif u < 0.30 and filled:
                a2, x2 = filled[rng.integers(len(filled))]
                P[a, x] = P[a2, x2]
            else:
                k = int(rng.integers(max(2, lo), hi + 1))
                S = rng.choice(n, size=k, replace=False)
                w = rng.uniform(0.05, 1.0, size=k)
                P[a, x, S] = w / w.sum()
            filled.append((a, x))
    # Forced special cases: two point masses on the same target, one on
    # another target, and one duplicated row across different states.
    t = int(rng.integers(n))
    for (a, x) in [(0, 1), (m - 1, 2)]:
        P[a, x] = 0.0
        P[a, x, t] = 1.0
    P[0, 3] = 0.0
    P[0, 3, (t + 1) % n] = 1.0
    P[m - 1, 4] = P[0, 5]
    uniform_rows = set()
    if mixed:
        while len(uniform_rows) < n_uniform:
            # states >= 6 so the forced special rows above are kept
            uniform_rows.add((int(rng.integers(m)), int(rng.integers(6, n - 1))))
        for (a, x) in uniform_rows:
            P[a, x] = 1.0 / n
    if rewards:
        R = np.vectorize(_nice)(rng.uniform(-1, 1, size=(m, n, n)))
    else:
        R = np.zeros((m, n, n))
    r_base = None
    if mixed and rewards:
        r_base = np.array([_nice(v) for v in rng.uniform(-1, 1, size=n)])
        override = rng.random((m, n, n)) < 0.25
        R = np.where(override & (P > 0), R, r_base[None, :, None])
    elif rewards:
        R = np.where(P > 0, R, 0.0)
    if bisimilar:
        P[:, n - 1] = P[:, 0]
        R[:, n - 1] = R[:, 0]
    state_names = action_names = None
    if names:
        state_names = [STATE_WORDS[i % len(STATE_WORDS)] + ("" if i < len(STATE_WORDS) else str(i))
                       for i in range(n)]
        action_names = ACTION_WORDS[:m] if m <= len(ACTION_WORDS) else \
            ["act%d" % i for i in range(m)]
    return Model(P=P, R=R, state_names=state_names, action_names=action_names,
                 r_base=r_base, uniform_rows=uniform_rows,
                 note="seed=%d n=%d m=%d rewards=%s bisimilar=%s" %
                 (seed, n, m, rewards, bisimilar))


# --------------------------------------------------------------------------
# Cassandra writer
# --------------------------------------------------------------------------

FORMS = ("sparse", "row", "matrix", "named", "mixed")


def _f(v):
    return repr(float(v))


def write_cassandra(model, form, seed=0):
    """Cassandra POMDP text in MDP mode (no observations).

    Forms: ``sparse`` (``T: a : s : s' p`` lines, shuffled), ``row``
    (``T: a : s`` + a line of n numbers), ``matrix`` (``T: a`` + n lines),
    ``named`` (name lists, sparse lines referring to names), ``mixed``
    (comments, a mix of row/sparse lines, ``uniform`` rows, ``R: * : s : *``
    wildcards followed by overriding ``R: a : s : s'`` lines).
    Rewards are ``R: a : s : s' v`` lines.
    """
    rng = np.random.default_rng(seed)
    m, n = model.m, model.n
    P, R = model.P, model.R
    named = form == "named"
    if named and model.state_names is None:
        raise ValueError("named form needs a model with names")
    sname = (lambda x: model.state_names[x]) if named else str
    aname = (lambda a: model.action_names[a]) if named else str
    out = []
    if form == "mixed":
        out.append("# random MDP, %s" % model.note)
        out.append("# mixed form: comments, uniform rows, wildcard rewards")
    out.append("discount: 0.95")
    out.append("values: reward")
    out.append("states: " + (" ".join(model.state_names) if named else str(n)))
    out.append("actions: " + (" ".join(model.action_names) if named else str(m)))
    out.append("")

    if form in ("sparse", "named"):
        lines = ["T: %s : %s : %s %s" % (aname(a), sname(x), sname(y), _f(P[a, x, y]))
                 for a in range(m) for x in range(n) for y in range(n) if P[a, x, y] > 0]
        rng.shuffle(lines)
        out.extend(lines)
    elif form == "row":
        for a in range(m):
            for x in range(n):
                out.append("T: %d : %d" % (a, x))
                out.append(" ".join(_f(v) for v in P[a, x]))
    elif form == "matrix":
        for a in range(m):
            out.append("T: %d" % a)
            for x in range(n):
                out.append(" ".join(_f(v) for v in P[a, x]))
    elif form == "mixed":
        for a in range(m):
            out.append("# action %d" % a)
            for x in range(n):
                if (a, x) in model.uniform_rows:
                    out.append("T: %d : %d   # uniform row" % (a, x))
                    out.append("uniform")
                elif (a + x) % 2 == 0:
                    out.append("T: %d : %d" % (a, x))
                    out.append(" ".join(_f(v) for v in P[a, x]) + "  # row form")
                else:
                    for y in range(n):
                        if P[a, x, y] > 0:
                            out.append("T: %d : %d : %d %s" % (a, x, y, _f(P[a, x, y])))
    else:
        raise ValueError("unknown form " + form)

    out.append("")
    if form == "mixed" and model.r_base is not None:
        out.append("# default reward of each start state, then overrides")
        for x in range(n):
            out.append("R: * : %d : * %s" % (x, _f(model.r_base[x])))
        for a in range(m):
            for x in range(n):
                for y in range(n):
                    if R[a, x, y] != model.r_base[x]:
                        out.append("R: %d : %d : %d %s" % (a, x, y, _f(R[a, x, y])))
    else:
        for a in range(m):
            for x in range(n):
                for y in range(n):
                    if R[a, x, y] != 0:
                        out.append("R: %s : %s : %s %s" % (aname(a), sname(x), sname(y),
                                                           _f(R[a, x, y])))
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------
# Minimal Cassandra parser (for the subset written above; no diagnostics)
# --------------------------------------------------------------------------

_KEYWORDS = {"discount", "values", "states", "actions", "observations", "start",
             "T", "O", "R", "E"}


def parse_cassandra(text):
    """Parse MDP-mode Cassandra text (the forms the writer emits, plus
    ``identity``).  Later specifications override earlier ones.  Returns a
    Model.  Unspecified transitions are left 0; no validation is done."""
    text = re.sub(r"#[^\n]*", "", text)
    toks = re.findall(r":|[^\s:]+", text)
    pos = 0

    def peek(k=0):
        return toks[pos + k] if pos + k < len(toks) else None

    def take():
        nonlocal pos
        pos += 1
        return toks[pos - 1]

    def at_keyword():
        return peek() in _KEYWORDS and peek(1) == ":"

    states = actions = None
    n = m = 0
    P = R = None

    def index(tok, names, count):
        if tok == "*":
            return list(range(count))
        if names and tok in names:
            return [names.index(tok)]
        return [int(tok)]

    while pos < len(toks):
        kw = take()
        assert take() == ":", "expected ':' after " + kw
        if kw in ("discount", "values"):
            take()
        elif kw in ("states", "actions"):
            lst = []
            while pos < len(toks) and not at_keyword():
                lst.append(take())
            if len(lst) == 1 and lst[0].isdigit():
                cnt, names = int(lst[0]), None
            else:
                cnt, names = len(lst), lst
            if kw == "states":
                n, states = cnt, names
            else:
                m, actions = cnt, names
            if n and m and P is None:
                P = np.zeros((m, n, n))
                R = np.zeros((m, n, n))
        elif kw == "T":
            A = index(take(), actions, m)
            if peek() != ":":
                if peek() in ("uniform", "identity"):
                    w = take()
                    mat = np.full((n, n), 1.0 / n) if w == "uniform" else np.eye(n)
                else:
                    mat = np.array([float(take()) for _ in range(n * n)]).reshape(n, n)
                for a in A:
                    P[a] = mat
                continue
            take()
            X = index(take(), states, n)
            if peek() != ":":
                if peek() == "uniform":
                    take()
                    row = np.full(n, 1.0 / n)
                else:
                    row = np.array([float(take()) for _ in range(n)])
                for a in A:
                    for x in X:
                        P[a, x] = row
                continue
            take()
            Y = index(take(), states, n)
            v = float(take())
            for a in A:
                for x in X:
                    for y in Y:
                        P[a, x, y] = v
        elif kw == "R":
            A = index(take(), actions, m)
            take()
            X = index(take(), states, n)
            take()
            Y = index(take(), states, n)
            v = float(take())
            for a in A:
                for x in X:
                    for y in Y:
                        R[a, x, y] = v
        else:
            raise ValueError("unsupported keyword " + kw)
    return Model(P=P, R=R, state_names=states, action_names=actions)


# --------------------------------------------------------------------------
# Dump-like output
# --------------------------------------------------------------------------

def format_states(res):
    n = res.d.shape[0]
    lines = ["x\ty\tdist"]
    for x in range(n):
        for y in range(n):
            lines.append("%d\t%d\t%.9g" % (x, y, res.d[x, y]))
    return "\n".join(lines) + "\n"


def format_pairs(res):
    n, m = res.D.shape[:2]
    lines = ["x\ta\ty\tb\tdist"]
    for x, a, y, b in itertools.product(range(n), range(m), range(n), range(m)):
        lines.append("%d\t%d\t%d\t%d\t%.9g" % (x, a, y, b, res.D[x, a, y, b]))
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------
# Self-test
# --------------------------------------------------------------------------

def _det_model(succ, rew):
    """Deterministic MDP: succ[x][a] = next state, rew[x][a] = reward."""
    n, m = len(succ), len(succ[0])
    P = np.zeros((m, n, n))
    R = np.zeros((m, n, n))
    for x in range(n):
        for a in range(m):
            P[a, x, succ[x][a]] = 1.0
            R[a, x, succ[x][a]] = rew[x][a]
    return Model(P=P, R=R)


def selftest():
    results = []

    def check(name, cond, detail=""):
        results.append(bool(cond))
        print("%s %s%s" % ("ok  " if cond else "FAIL", name, (" -- " + detail) if detail else ""))

    rng = np.random.default_rng(12345)

    # 1. Kantorovich on a 1-D line metric = L1 distance between the CDFs.
    for k in (2, 5, 9):
        pts = np.sort(rng.uniform(0, 3, size=k))
        d = np.abs(pts[:, None] - pts[None, :])
        for trial in range(3):
            p = rng.random(k) * (rng.random(k) < 0.7)
            q = rng.random(k) * (rng.random(k) < 0.7)
            p[0] += 0.1
            q[-1] += 0.1
            p, q = p / p.sum(), q / q.sum()
            cdf = np.sum(np.abs(np.cumsum(p) - np.cumsum(q))[:-1] * np.diff(pts))
            v_lp, v_sh = kantorovich_lp(p, q, d), kantorovich(p, q, d)
            v_b = KantorovichBatch([p, q], [(0, 1)]).solve(d)[0]
            check("K line k=%d #%d" % (k, trial),
                  max(abs(v_lp - cdf), abs(v_sh - cdf), abs(v_b - cdf)) < 1e-9,
                  "cdf=%.12g lp=%.12g short=%.12g batch=%.12g" % (cdf, v_lp, v_sh, v_b))

    # 2. Uniform-on-k vs uniform-on-k: optimum is an assignment (Birkhoff).
    for k in (3, 6):
        pts = rng.random((2 * k, 2))
        d = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
        p = np.r_[np.full(k, 1 / k), np.zeros(k)]
        q = np.r_[np.zeros(k), np.full(k, 1 / k)]
        ri, ci = linear_sum_assignment(d[:k, k:])
        ref = d[:k, k:][ri, ci].sum() / k
        check("K assignment k=%d" % k, abs(kantorovich(p, q, d) - ref) < 1e-9)

    # 3. Shortcuts agree with the plain LP on random metrics.
    pts = rng.random((7, 3))
    d = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
    q = rng.random(7)
    q /= q.sum()
    dirac = np.eye(7)[2]
    ok = (abs(kantorovich(dirac, q, d) - kantorovich_lp(dirac, q, d)) < 1e-9 and
          abs(kantorovich(q, dirac, d) - kantorovich_lp(q, dirac, d)) < 1e-9 and
          abs(kantorovich(dirac, np.eye(7)[5], d) - d[2, 5]) < 1e-12 and
          kantorovich(q, q.copy(), d) == 0.0)
    check("K shortcuts", ok)

    # 4. Ground distances.
    Ppath = np.zeros((1, 5, 5))
    for x in range(4):
        Ppath[0, x, x + 1] = 1.0
    Ppath[0, 4, 4] = 1.0
    d0 = hops_ground(Ppath)
    check("hops path graph", np.allclose(d0, np.abs(np.subtract.outer(range(5), range(5))) / 4))
    # 0 -> 1 (action 0), 2 -> 1 (action 1): path 0-1-2, state 3 isolated.
    Pdis = np.zeros((2, 4, 4))
    Pdis[0, 0, 1] = Pdis[0, 1, 1] = Pdis[0, 2, 2] = Pdis[0, 3, 3] = 1.0
    Pdis[1] = np.eye(4)
    Pdis[1, 2] = [0, 0.5, 0.5, 0]
    d0 = hops_ground(Pdis)
    exp = np.array([[0, .5, 1, 1], [.5, 0, .5, 1], [1, .5, 0, 1], [1, 1, 1, 0]])
    check("hops disconnected", np.allclose(d0, exp), str(d0))
    Pnone = np.zeros((1, 3, 3))
    Pnone[0] = np.eye(3)
    check("hops no edges", np.allclose(hops_ground(Pnone), zero_one_ground(3)))

    # 5. Deterministic 3-cycle 0->1->2->0, r = (1,0,0), gamma .5, c_r 1, c_g 0:
    #    d01 = 1 + g d12, d12 = g d20, d20 = 1 + g d01
    #    => d01 = (1+g^2)/(1-g^3) = 10/7, d12 = 6/7, d20 = 12/7.
    mdl = _det_model([[1], [2], [0]], [[1.0], [0.0], [0.0]])
    res = compute_metric(mdl, gamma=0.5, ground_weight=0, reward_weight=1, tol=1e-12)
    exp = np.array([[0, 10 / 7, 12 / 7], [10 / 7, 0, 6 / 7], [12 / 7, 6 / 7, 0]])
    check("3-cycle d*", np.allclose(res.d, exp, atol=1e-9), str(res.d))

    # 6. Two states, two actions a,b:  P(0,a)=d0 P(0,b)=d1 P(1,.)=d1,
    #    r(0,a)=1 r(0,b)=0 r(1,a)=0 r(1,b)=.5, c_r=1.  With t = d(0,1):
    #    delta(0a,1a)=1+gt+c delta(0a,1b)=.5+gt+c delta(0b,1a)=c delta(0b,1b)=.5+c
    #    (c = c_g d0(0,1) = c_g) => Hausdorff = .5 + c + g t, t = (.5+c)/(1-g).
    mdl = _det_model([[0, 1], [1, 1]], [[1.0, 0.0], [0.0, 0.5]])
    for cg, t in ((0.0, 1.0), (0.1, 1.2)):
        res = compute_metric(mdl, gamma=0.5, ground_weight=cg, reward_weight=1, tol=1e-12)
        D = res.D
        exp_D = {(0, 0, 1, 0): 1 + 0.5 * t + cg, (0, 0, 1, 1): 0.5 + 0.5 * t + cg,
                 (0, 1, 1, 0): cg, (0, 1, 1, 1): 0.5 + cg,
                 (0, 0, 0, 1): 1 + 0.5 * t, (1, 0, 1, 1): 0.5}
        ok = abs(res.d[0, 1] - t) < 1e-9 and all(abs(D[k] - v) < 1e-9 for k, v in exp_D.items())
        check("2-state 2-action c_g=%g" % cg, ok, "d01=%.12g" % res.d[0, 1])

    # 7. Stochastic: 0 -> {1:.5, 2:.5}, 3 -> {1:.25, 2:.75}, 1 and 2 absorbing;
    #    hops: d0(1,2)=d0(0,3)=1, others 1/2.  gamma=.5, c_g=.5, c_r=0:
    #    d12 = .5/(1-.5) = 1, d03 = .5 + .5 (.25 d12) = .625, d01 = d02 = .5,
    #    d31 = .25 + .5 (.75) = .625, d32 = .25 + .5 (.25) = .375.
    P = np.zeros((1, 4, 4))
    P[0, 0, 1] = P[0, 0, 2] = 0.5
    P[0, 3, 1], P[0, 3, 2] = 0.25, 0.75
    P[0, 1, 1] = P[0, 2, 2] = 1.0
    res = compute_metric(Model(P=P, R=np.zeros_like(P)), gamma=0.5, ground_weight=0.5,
                         tol=1e-12)
    exp = np.array([[0, .5, .5, .625], [.5, 0, 1, .625], [.5, 1, 0, .375],
                    [.625, .625, .375, 0]])
    check("4-state stochastic d*", np.allclose(res.d, exp, atol=1e-9), str(res.d))

    # 8. Random models: bisimilar states, symmetry, triangle inequality,
    #    fixed-point residual, batch == per-pair LPs, writer round trip.
    for seed, form in ((7, "sparse"), (8, "mixed"), (9, "named")):
        mdl = generate_model(seed, 8, 3, bisimilar=True, names=(form == "named"),
                             mixed=(form == "mixed"))
        n, m = mdl.n, mdl.m
        back = parse_cassandra(write_cassandra(mdl, form, seed))
        check("round trip %s" % form,
              np.array_equal(back.P, mdl.P) and np.array_equal(back.R, mdl.R))
        for form2 in ("row", "matrix"):
            back = parse_cassandra(write_cassandra(mdl, form2, seed))
            check("round trip %s (seed %d)" % (form2, seed),
                  np.array_equal(back.P, mdl.P) and np.array_equal(back.R, mdl.R))

        res0 = compute_metric(mdl, gamma=0.5, ground_weight=0.0, reward_weight=1.0)
        check("bisimilar states at 0 (c_g=0) seed %d" % seed,
              res0.d[0, n - 1] < 1e-9 and res0.d.max() > 1e-3,
              "d=%.3g max=%.3g" % (res0.d[0, n - 1], res0.d.max()))
        res = compute_metric(mdl, gamma=0.8, ground_weight=0.3, reward_weight=0.7)
        check("bisimilar states at c_g d0 seed %d" % seed,
              abs(res.d[0, n - 1] - 0.3 * res.d0[0, n - 1]) < 1e-8)
        d = res.d
        # tri = max over x,y,z of d(x,z) - d(x,y) - d(y,z)
        tri = max((d[x, z] - d[x, y] - d[y, z]) for x in range(n) for y in range(n)
                  for z in range(n))
        check("d* symmetric, triangle seed %d" % seed,
              np.allclose(d, d.T, atol=1e-12) and tri < 1e-8 and
              (np.diag(d) == 0).all() and (d >= 0.3 * res.d0 - 1e-12).all(),
              "tri=%.3g" % tri)
        Df = res.D.reshape(n * m, n * m)
        tri = max(np.max(Df[i][None, :] - Df[i][:, None] - Df) for i in range(n * m))
        check("D symmetric, triangle, zero diagonal seed %d" % seed,
              np.allclose(Df, Df.T, atol=1e-12) and tri < 1e-8 and
              (np.diag(Df) == 0).all(), "tri=%.3g" % tri)
        # fixed point: one more F step moves d* by at most tol-ish
        r2 = compute_metric(mdl, gamma=0.8, ground_weight=0.3, reward_weight=0.7,
                            tol=1e-10)
        check("converged within bound seed %d" % seed,
              np.abs(r2.d - res.d).max() <= 1e-7 + 1e-9,
              "%.3g" % np.abs(r2.d - res.d).max())

    mdl = generate_model(3, 6, 2)
    t0 = time.time()
    a = compute_metric(mdl, gamma=0.5, reward_weight=0.5, tol=1e-8)
    b = compute_metric(mdl, gamma=0.5, reward_weight=0.5, tol=1e-8, batch=False)
    check("batched LP == per-pair LPs",
          a.iterations == b.iterations and np.abs(a.D - b.D).max() < 1e-9,
          "maxdiff=%.3g (%.1fs)" % (np.abs(a.D - b.D).max(), time.time() - t0))

    # 9. gamma .9, tol 1e-7 on the largest size used: stopping rule met, the
    #    result within tol of a much tighter solve, and the timing.
    mdl = generate_model(21, 13, 4)
    res = compute_metric(mdl, gamma=0.9, reward_weight=0.5, tol=1e-7)
    tight = compute_metric(mdl, gamma=0.9, reward_weight=0.5, tol=1e-11)
    err = np.abs(res.d - tight.d).max()
    check("gamma .9 n=13 m=4 stopping rule",
          res.last_diff <= 1e-7 * 0.1 / 0.9 and err <= 1e-7,
          "%d iterations (%d at tol 1e-11), |d - d_tight| = %.2g, %.1fs"
          % (res.iterations, tight.iterations, err, res.seconds))

    npass = sum(results)
    print("%d passed, %d failed" % (npass, len(results) - npass))
    return 0 if npass == len(results) else 1


# --------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------

def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--selftest":
        return selftest()
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    g = sub.add_parser("gen", help="print a random model")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--states", type=int, default=8)
    g.add_argument("--actions", type=int, default=2)
    g.add_argument("--form", choices=FORMS, default="sparse")
    g.add_argument("--bisimilar", action="store_true")
    g.add_argument("--no-rewards", action="store_true")
    mt = sub.add_parser("metric", help="compute the metric of a model file")
    mt.add_argument("file")
    mt.add_argument("--gamma", type=float)
    mt.add_argument("--ground-weight", type=float)
    mt.add_argument("--reward-weight", type=float)
    mt.add_argument("--ground", choices=("hops", "zero-one"), default="hops")
    mt.add_argument("--tol", type=float, default=1e-7)
    mt.add_argument("--states", dest="what", action="store_const", const="states")
    mt.add_argument("--pairs", dest="what", action="store_const", const="pairs")
    a = ap.parse_args(argv)
    if a.cmd == "gen":
        mdl = generate_model(a.seed, a.states, a.actions, rewards=not a.no_rewards,
                             bisimilar=a.bisimilar, names=a.form == "named",
                             mixed=a.form == "mixed")
        sys.stdout.write(write_cassandra(mdl, a.form, a.seed))
        return 0
    with open(a.file) as fh:
        mdl = parse_cassandra(fh.read())
    res = compute_metric(mdl, a.gamma, a.ground_weight, a.reward_weight, a.ground, a.tol)
    sys.stdout.write(format_pairs(res) if a.what == "pairs" else format_states(res))
    print("# %d iterations, last diff %.3g, %.2fs" % (res.iterations, res.last_diff,
                                                     res.seconds), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
