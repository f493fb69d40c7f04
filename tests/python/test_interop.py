# SPDX-License-Identifier: MIT
"""Issue 25's Python features: Gymnasium dicts, sparse input, pickling,
Ctrl-C outside compile, parity with the CLI, types.  Every answer comes
from outside the code under test: numpy value iteration on the dict, the
dense constructor, the CLI, hand-worked numbers."""
import ast
import builtins
import copy
import json
import multiprocessing
import os
import pickle
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest
import scipy.sparse as sp

import mdpm

ROOT = os.environ.get("MDPM_SOURCE_ROOT", os.path.join(os.path.dirname(__file__), "..", ".."))
CLI = os.environ.get("MDPM", os.path.join(ROOT, "build", "tools", "mdpm"))
GRID = os.path.join(ROOT, "examples", "grid.mdp")
GRID_DEMO = os.path.join(ROOT, "examples", "grid.demo")


def cli(*args, check=True, stdin=None):
    r = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True, input=stdin)
    if check and r.returncode != 0:
        raise AssertionError(f"mdpm {' '.join(map(str, args))}: {r.returncode}\n{r.stderr}")
    return r


# ------------------------------------------------- Gymnasium toy-text dicts
# Written here from the environments' public definitions (Gymnasium's
# docs and env code, read, not copied): P[s][a] = [(p, s2, r, terminated)].

def frozen_lake(desc=("SFFF", "FHFH", "FFFH", "HFFG"), slippery=True):
    rows, cols = len(desc), len(desc[0])
    moves = {0: (0, -1), 1: (1, 0), 2: (0, 1), 3: (-1, 0)}  # left, down, right, up
    P = {}
    for r in range(rows):
        for c in range(cols):
            s = r * cols + c
            P[s] = {}
            for a in range(4):
                if desc[r][c] in "GH":  # terminal: a terminating self-loop
                    P[s][a] = [(1.0, s, 0.0, True)]
                    continue
                out = []
                for b, p in (((a - 1) % 4, 1 / 3), (a, 1 / 3), ((a + 1) % 4, 1 / 3)) if slippery \
                        else ((a, 1.0),):
                    dr, dc = moves[b]
                    nr, nc = min(max(r + dr, 0), rows - 1), min(max(c + dc, 0), cols - 1)
                    letter = desc[nr][nc]
                    out.append((p, nr * cols + nc, 1.0 if letter == "G" else 0.0, letter in "GH"))
                P[s][a] = out
    return P


def cliff_walking(slippery=False):
    rows, cols = 4, 12
    moves = {0: (-1, 0), 1: (0, 1), 2: (1, 0), 3: (0, -1)}  # up, right, down, left
    start = 3 * cols
    P = {}
    for s in range(rows * cols):
        r, c = divmod(s, cols)
        P[s] = {}
        for a in range(4):
            dirs = [(a - 1) % 4, a, (a + 1) % 4] if slippery else [a]
            out = []
            for b in dirs:
                dr, dc = moves[b]
                nr, nc = min(max(r + dr, 0), rows - 1), min(max(c + dc, 0), cols - 1)
                if nr == 3 and 1 <= nc <= cols - 2:  # the cliff: back to the start
                    out.append((1 / len(dirs), start, -100.0, False))
                else:
                    out.append((1 / len(dirs), nr * cols + nc, -1.0, (nr, nc) == (3, cols - 1)))
            P[s][a] = out
    return P


TAXI_MAP = ["+---------+", "|R: | : :G|", "| : | : : |", "| : : : : |", "| | : | : |",
            "|Y| : |B: |", "+---------+"]


def taxi():
    locs = [(0, 0), (0, 4), (4, 0), (4, 3)]
    enc = lambda row, col, p, d: ((row * 5 + col) * 5 + p) * 4 + d  # noqa: E731
    P = {s: {} for s in range(500)}
    for row in range(5):
        for col in range(5):
            for p in range(5):
                for d in range(4):
                    s = enc(row, col, p, d)
                    for a in range(6):
                        nrow, ncol, np_, rew, done = row, col, p, -1.0, False
                        if a == 0:
                            nrow = min(row + 1, 4)
                        elif a == 1:
                            nrow = max(row - 1, 0)
                        elif a == 2 and TAXI_MAP[1 + row][2 * col + 2] == ":":
                            ncol = min(col + 1, 4)
                        elif a == 3 and TAXI_MAP[1 + row][2 * col] == ":":
                            ncol = max(col - 1, 0)
                        elif a == 4:
                            if p < 4 and (row, col) == locs[p]:
                                np_ = 4
                            else:
                                rew = -10.0
                        elif a == 5:
                            if p == 4 and (row, col) == locs[d]:
                                np_, rew, done = d, 20.0, True
                            elif p == 4 and (row, col) in locs:
                                np_ = locs.index((row, col))
                            else:
                                rew = -10.0
                        P[s][a] = [(1.0, enc(nrow, ncol, np_, d), rew, done)]
    return P


def dict_value_iteration(P, gamma, tol=1e-12):
    """Q* of the dict itself: Q(s,a) = sum p (r + gamma (not done) V(s2))."""
    n, m = len(P), len(P[0])
    V = np.zeros(n)
    while True:
        Q = np.array([[sum(p * (r + (0.0 if done else gamma * V[t])) for p, t, r, done in P[s][a])
                       for a in range(m)] for s in range(n)])
        Vn = Q.max(axis=1)
        if np.max(np.abs(Vn - V)) <= tol * (1 - gamma) / gamma:
            return Q
        V = Vn


@pytest.mark.parametrize("name, P, gamma", [
    ("frozenlake4x4-slippery", frozen_lake(), 0.95),
    ("frozenlake4x4", frozen_lake(slippery=False), 0.9),
    ("cliffwalking", cliff_walking(), 0.9),
    ("cliffwalking-slippery", cliff_walking(slippery=True), 0.9),
    ("taxi", taxi(), 0.9),
])
def test_gymnasium_q_star(name, P, gamma):
    model = mdpm.Model.from_gymnasium(P)
    n, m = len(P), len(P[0])
    assert model.shape == (n + 1, m)  # every one of these terminates: one sink
    sink = n
    assert np.all(model.P[sink, :, sink] == 1) and np.all(model.r[sink] == 0)
    Q = mdpm.solve(model, gamma=gamma, tol=1e-12)
    Qref = dict_value_iteration(P, gamma)
    assert np.max(np.abs(Q[:n] - Qref)) < 1e-9, name
    # the greedy policy agrees wherever the reference's best action is clear
    gap = np.sort(Qref, axis=1)[:, -1] - np.sort(Qref, axis=1)[:, -2]
    clear = gap > 1e-6
    assert np.array_equal(Q[:n].argmax(1)[clear], Qref.argmax(1)[clear])


def test_gymnasium_conversion_by_hand():
    P = frozen_lake()
    model = mdpm.Model.from_gymnasium(P, discount=0.9)
    assert model.discount == 0.9
    # state 0, LEFT: up and left both stay in 0 (summed), down reaches 4
    assert model.P[0, 0, 0] == pytest.approx(2 / 3, abs=1e-15)
    assert model.P[0, 0, 4] == pytest.approx(1 / 3, abs=1e-15)
    # state 14, RIGHT: 1/3 each to 10 (up), 15 (the goal: terminates -> sink), 14 (down wall)
    assert model.P[14, 2, 16] == pytest.approx(1 / 3) and model.P[14, 2, 15] == 0
    assert model.R[14, 2, 16] == 1 and model.r[14, 2] == pytest.approx(1 / 3)
    # holes and the goal lead to the sink, not to themselves
    assert model.P[5, 0, 16] == 1 and model.P[15, 3, 15] == 0
    # duplicate successors with different rewards: the expectation
    Q = {0: {0: [(0.25, 1, 4.0, False), (0.25, 1, 0.0, False), (0.5, 0, -2.0, False)]},
         1: {0: [(1.0, 1, 1.0, False)]}}
    mm = mdpm.Model.from_gymnasium(Q)
    assert mm.shape == (2, 1)  # nothing terminates: no sink
    assert mm.P[0, 0].tolist() == [0.5, 0.5]
    assert mm.R[0, 0, 1] == 2.0 and mm.r[0, 0] == pytest.approx(0.25 * 4 - 1.0)


@pytest.mark.parametrize("P, msg", [
    ({}, "no states"),
    ({0: {0: [(1.0, 1, 0, False)]}}, "next state 1"),
    ({0: {0: [(1.5, 0, 0, False)]}}, r"probability 1.5"),
    ({0: {0: [(0.5, 0, 0, False)]}}, "row"),
    ({0: {0: [(1.0, 0, 0, False)]}, 1: {}}, "P\\[1\\] has 0 actions"),
    ({0: {0: [(1.0, 0)]}}, "expected"),
    ({0: {0: []}}, "empty"),
    ({0: {0: [(1.0, 0, float("nan"), False)]}}, "not finite"),
    ({0: {1: [(1.0, 0, 0, False)]}}, "no action 0"),
])
def test_gymnasium_errors(P, msg):
    with pytest.raises(ValueError, match=msg):
        mdpm.Model.from_gymnasium(P)


# ------------------------------------------------------------ sparse input

def random_dense(seed, n, m, branch=0.3):
    rng = np.random.default_rng(seed)
    P = np.zeros((n, m, n))
    for s in range(n):
        for a in range(m):
            k = max(1, int(branch * n))
            succ = rng.choice(n, size=k, replace=False)
            w = rng.random(k) + 0.05
            P[s, a, succ] = w / w.sum()
    return P, rng.uniform(-1, 1, (n, m))


def test_sparse_forms_equal_dense(tmp_path):
    n, m = 9, 3
    P, R = random_dense(4, n, m)
    dense = mdpm.Model(P, R, discount=0.8)
    flat = P.reshape(n * m, n)
    c = sp.coo_matrix(flat)
    # duplicates: split every entry in two halves, in a shuffled order
    rows = np.concatenate([c.row, c.row])
    cols = np.concatenate([c.col, c.col])
    probs = np.concatenate([c.data / 2, c.data / 2])
    order = np.random.default_rng(0).permutation(rows.size)
    forms = [
        mdpm.Model(sp.csr_matrix(flat), R, discount=0.8),
        mdpm.Model([sp.csr_matrix(P[:, a, :]) for a in range(m)], R, discount=0.8),
        mdpm.Model.from_sparse((rows[order], cols[order], probs[order]), R, shape=(n, m), discount=0.8),
        mdpm.Model.from_sparse(sp.csc_matrix(flat), R, discount=0.8),
    ]
    for f in forms:
        assert f.shape == (n, m)
        assert np.allclose(f.P, dense.P, rtol=0, atol=1e-15)
        # the same tables give the same text, hash and metric file
        if np.array_equal(f.P, dense.P):
            assert np.array_equal(f.R, dense.R) and f.source_hash == dense.source_hash
            assert f.to_string() == dense.to_string()
    assert mdpm.compile(forms[0]).data == mdpm.compile(dense).data
    # write / read round trip, and the CLI on the written file
    path = tmp_path / "sparse.mdp"
    forms[0].write(path)
    back = mdpm.Model.read(path)
    assert np.array_equal(back.P, dense.P) and np.allclose(back.r, dense.r, rtol=0, atol=1e-15)
    cli("compile", path, "-o", tmp_path / "cli.mdpm", "--gamma", 0.8, "--precision", "f32", "--quiet")
    from_cli = mdpm.load(tmp_path / "cli.mdpm")
    assert mdpm.compile(back, gamma=0.8).data == from_cli.data
    mine = mdpm.compile(forms[0], gamma=0.8)
    assert np.array_equal(mine.states, from_cli.states) and np.array_equal(mine.pairs, from_cli.pairs)


def test_sparse_per_transition_rewards():
    n, m = 6, 2
    P, _ = random_dense(7, n, m, branch=0.5)
    Rfull = np.random.default_rng(1).uniform(-1, 1, (n, m, n)) * (P > 0)
    dense = mdpm.Model(P, Rfull)
    flat = P.reshape(n * m, n)
    Rflat = sp.csr_matrix(Rfull.reshape(n * m, n))
    a = mdpm.Model(sp.csr_matrix(flat), Rflat)
    c = sp.coo_matrix(flat)
    b = mdpm.Model.from_sparse((c.row, c.col, c.data, Rfull.reshape(n * m, n)[c.row, c.col]), shape=(n, m))
    for f in (a, b):
        assert np.array_equal(f.P, dense.P) and np.array_equal(f.R, dense.R)
        assert np.allclose(f.r, (P * Rfull).sum(axis=2), rtol=0, atol=1e-14)


@pytest.mark.parametrize("args, kw, exc, msg", [
    (((np.array([0]), np.array([0]), np.array([1.0])),), {}, ValueError, "shape"),
    (((np.array([5]), np.array([0]), np.array([1.0])),), dict(shape=(1, 1)), ValueError, "rows\\[0\\] = 5"),
    (((np.array([0]), np.array([-1]), np.array([1.0])),), dict(shape=(1, 1)), ValueError, "cols"),
    (((np.array([0]), np.array([0]), np.array([2.0])),), dict(shape=(1, 1)), ValueError, "probability"),
    (((np.array([0.5]), np.array([0]), np.array([1.0])),), dict(shape=(1, 1)), TypeError, "integers"),
    (((np.array([0, 0]), np.array([0]), np.array([1.0])),), dict(shape=(1, 1)), ValueError, "length"),
    (((np.array([0]), np.array([0]), np.array([0.5])),), dict(shape=(1, 1)), mdpm.Error, "sum"),
    ((sp.csr_matrix(np.eye(3)[:2]),), {}, ValueError, "shape"),
    (([np.eye(2)],), {}, TypeError, "scipy.sparse"),
])
def test_sparse_errors(args, kw, exc, msg):
    with pytest.raises(exc, match=msg):
        mdpm.Model.from_sparse(*args, **kw)


# ---------------------------------------------------------------- pickling

def _compile_in_child(model):
    return mdpm.compile(model, gamma=0.8)


def test_pickle_and_deepcopy(tmp_path):
    P, R = random_dense(3, 7, 2)
    models = [mdpm.Model.read(GRID), mdpm.Model(P, R, states=[f"s{i}" for i in range(7)], discount=0.7),
              mdpm.Model.parse("discount: 0.5\nvalues: cost\nstates: 2\nactions: 1\nstart: 0.25 0.75\n"
                               "T: * : 0 : 1 1.0\nT: * : 1 : 1 1.0\nR: * : * : * : * 2.5\n")]
    for mo in models:
        for other in (pickle.loads(pickle.dumps(mo)), copy.deepcopy(mo), copy.copy(mo)):
            for k in ("P", "R", "r"):
                assert np.array_equal(getattr(other, k), getattr(mo, k)), k
            assert (other.states, other.actions, other.discount, other.values_cost, other.source_hash) == \
                (mo.states, mo.actions, mo.discount, mo.values_cost, mo.source_hash)
            assert (other.start is None) == (mo.start is None)
            if mo.start is not None:
                assert np.array_equal(other.start, mo.start)
            assert mdpm.compile(other, gamma=0.8).data == mdpm.compile(mo, gamma=0.8).data
    for store in ("pairs", "states"):
        met = mdpm.compile(models[0], store=store)
        for other in (pickle.loads(pickle.dumps(met)), copy.deepcopy(met)):
            assert other.data == met.data and other.info == met.info
            assert np.array_equal(other.states, met.states)
    # across processes: models go out, metrics come back, equal to a local compile
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(2) as pool:
        got = pool.map(_compile_in_child, models[:2])
    for mo, met in zip(models, got):
        assert met.data == mdpm.compile(mo, gamma=0.8).data


# ------------------------------------------------------------------ Ctrl-C

@pytest.fixture(scope="module")
def slow_states_metric(tmp_path_factory):
    """A states-store metric whose D is derived by a transport LP per entry
    (32-successor rows): .pairs takes about 5 s, classify with every pair
    demonstrated 7 s, an eer query longer (measured on this 2-core box)."""
    d = tmp_path_factory.mktemp("slowm")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mdpm.ConvergenceWarning)
        model = mdpm.gen("random", states=80, actions=4, branch=0.4, seed=2)
        met = mdpm.compile(model, store="states", gamma=0.9, max_iter=2, learner="paper")
    met.save(d / "slow.mdpm")
    model.write(d / "slow.mdp")
    return str(d)


CASES_SIGINT = {
    # gamma = 1 - 1e-6 and tol 1e-12: 10^7 sweeps, about 100 s uninterrupted
    "solve": "m = mdpm.Model.read(os.path.join(D, 'slow.mdp'))\n"
             "go = lambda: mdpm.solve(m, gamma=1 - 1e-6, tol=1e-12, reward='uniform')",
    "pairs": "met = mdpm.load(os.path.join(D, 'slow.mdpm'))\ngo = lambda: met.pairs",
    "classify": "met = mdpm.load(os.path.join(D, 'slow.mdpm'))\n"
                "demo = [(s, a) for s in range(met.n_states) for a in range(met.n_actions)]\n"
                "go = lambda: met.classify(demo, sigma=0.5)",
    "query": "met = mdpm.load(os.path.join(D, 'slow.mdpm'))\n"
             "go = lambda: met.query([(0, 0), (1, 1)], sigma=0.5, strategy='eer')",
}


@pytest.mark.parametrize("what", sorted(CASES_SIGINT))
def test_ctrl_c(what, slow_states_metric):
    script = "import os, signal, threading, time, mdpm\n" f"D = {slow_states_metric!r}\n" + \
        CASES_SIGINT[what] + textwrap.dedent("""
        t0 = time.perf_counter()
        threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
        try:
            go()
            print("finished", time.perf_counter() - t0)
        except KeyboardInterrupt:
            print("interrupted", time.perf_counter() - t0)
    """)  # and exit normally, an abandoned query still running: exit status 0
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       env=dict(os.environ), timeout=300)
    assert r.returncode == 0 and r.stdout.count(" ") == 1, r.stdout + r.stderr
    word, secs = r.stdout.split()
    assert word == "interrupted", r.stdout + r.stderr
    # 0.3 s to the signal, then one 50 ms poll after the current unit of
    # work (a sweep, a state, a row) and the unwinding; each of these runs
    # for 6 s or more uninterrupted (the fixture's docstring).  Under ASan
    # (MDPM_PY_ASAN) a state's classify alone takes about 0.5 s.
    assert float(secs) < (5.0 if os.environ.get("MDPM_PY_ASAN") else 2.0), secs


# ----------------------------------------------------------- CLI parity

def test_solve_details_as_cli():
    model = mdpm.Model.read(GRID)
    sol = mdpm.solve(model, details=True, gamma=0.9)
    r = cli("solve", GRID, "--gamma", 0.9, "--json")
    j = json.loads(r.stdout)
    assert np.allclose(sol.V, [s["V"] for s in j["states"]], rtol=1e-11, atol=1e-11)
    assert [list(np.flatnonzero(o)) for o in sol.optimal] == [s["optimal"] for s in j["states"]]
    assert f"{sol.sweeps} sweeps" in r.stderr and sol.gamma == 0.9
    assert np.array_equal(sol.V, sol.Q.max(axis=1))
    # a drawn reward, as --reward goal --seed 4
    sol = mdpm.solve(model, details=True, reward="goal", seed=4)
    j = json.loads(cli("solve", GRID, "--reward", "goal", "--seed", 4, "--json").stdout)
    assert np.allclose(sol.V, [s["V"] for s in j["states"]], rtol=1e-11, atol=1e-11)
    with pytest.raises(ValueError, match="reward"):
        mdpm.solve(model, reward="big")


@pytest.mark.parametrize("kind, kw, flags", [
    ("random", dict(states=8, actions=3, seed=5), "--states 8 --actions 3 --seed 5"),
    ("random", dict(states=(10, 30), actions=(2, 5), branch=(0.1, 0.5), seed=9),
     "--states 10:30 --actions 2:5 --branch 0.1:0.5 --seed 9"),
    ("grid", dict(width=5, height=3, slip=0.2), "--width 5 --height 3 --slip 0.2"),
    ("clusters", dict(link=0.4), "--link 0.4"),
])
def test_gen_as_cli(kind, kw, flags, tmp_path):
    p = tmp_path / "g.mdp"
    cli("gen", kind, *flags.split(), "-o", p)
    mine = mdpm.gen(kind, **kw)
    assert mine.to_string() == p.read_text()
    ref = mdpm.Model.read(p)
    assert mine.source_hash == ref.source_hash
    assert np.array_equal(mine.P, ref.P) and np.array_equal(mine.R, ref.R)


def parse_demo_text(text):
    return [tuple(ln.split()) for ln in text.splitlines() if ln and not ln.startswith("#")]


@pytest.mark.parametrize("kw, flags", [
    (dict(count=5), "--count 5"),
    (dict(fraction=0.5, seed=7), "--fraction 0.5 --seed 7"),
    (dict(count=6, eta=2.0, seed=3), "--count 6 --eta 2 --seed 3"),
])
def test_demo_as_cli(kw, flags):
    model = mdpm.Model.read(GRID)
    mine = mdpm.demo(model, **kw)
    ref = parse_demo_text(cli("demo", GRID, *flags.split()).stdout)
    assert [(model.states[s], model.actions[a]) for s, a in mine] == ref


def test_demo_without_rewards_as_cli(tmp_path):
    p = tmp_path / "g.mdp"
    cli("gen", "grid", "--width", 4, "--height", 4, "-o", p)
    model = mdpm.Model.read(p)
    with pytest.warns(UserWarning, match="no rewards"):
        mine = mdpm.demo(model, count=6, seed=11)
    ref = parse_demo_text(cli("demo", p, "--count", 6, "--seed", 11).stdout)
    assert [(model.states[s], model.actions[a]) for s, a in mine] == ref
    # every label optimal for the drawn reward
    sol = mdpm.solve(model, details=True, reward="uniform", seed=11)
    assert all(sol.optimal[s, a] for s, a in mine)
    with pytest.raises(ValueError, match="exactly one"):
        mdpm.demo(model, count=3, fraction=0.5)


def test_read_demo(tmp_path):
    model = mdpm.Model.read(GRID)
    met = mdpm.compile(model)
    rows = met.read_demo(GRID_DEMO)
    # by hand: the file's lines as (name, name), repeats kept
    ref = parse_demo_text(open(GRID_DEMO).read())
    assert sorted((model.states[s], model.actions[a]) for s, a in rows) == sorted(ref)
    assert np.array_equal(model.read_demo(GRID_DEMO), rows)
    # classify of what was read equals mdpm classify of the file
    out = cli("classify", _save(met, tmp_path), GRID_DEMO, "--names").stdout
    acts = [ln.split("\t")[1] for ln in out.splitlines()[1:]]
    pol = met.policy(rows)
    assert [("?" if a < 0 else model.actions[a]) for a in pol] == acts
    text = "# two\n0 1\n3 2\n0 1\n"
    assert mdpm.parse_demo(text, met).tolist() == [[0, 1], [0, 1], [3, 2]]
    with pytest.raises(mdpm.ParseError) as e:
        mdpm.parse_demo("0 1\nnowhere up\n", met, filename="d.demo")
    assert (e.value.file, e.value.line, e.value.column) == ("d.demo", 2, 1)
    with pytest.raises(FileNotFoundError):
        mdpm.read_demo(tmp_path / "missing.demo", met)


def _save(met, d):
    p = os.path.join(d, "m.mdpm")
    met.save(p)
    return p


def test_score_as_cli(tmp_path):
    model = mdpm.Model.read(GRID)
    met = mdpm.compile(model)
    mp = _save(met, tmp_path)
    demo = met.read_demo(GRID_DEMO)
    for sigma in (None, 0.05):
        pol = met.policy(demo, sigma=sigma)
        classify = cli("classify", mp, GRID_DEMO, *(["--sigma", sigma] if sigma else [])).stdout
        for d_py, d_cli in ((None, []), (demo, ["--demo", GRID_DEMO])):
            mine = mdpm.score(model, pol, demo=d_py)
            ref = json.loads(cli("score", GRID, "-", *d_cli, "--json", stdin=classify).stdout)
            for k in ("all", "undemonstrated", "best_constant", "uniform_random"):
                a, b = mine[k], ref[k]
                assert (a is None and b is None) or (np.isnan(a) and b is None) or a == pytest.approx(b), k
            assert mine["best_constant_action"] == ref["best_constant_action"]
            assert mine["undemonstrated_states"] == ref["undemonstrated_states"]
    # a hand-checked case: the optimal policy scores 1
    sol = mdpm.solve(model, details=True)
    assert mdpm.score(model, sol.Q.argmax(1))["all"] == 1.0
    # all ties ('?'): right only where every action is optimal; the worst
    # action everywhere: right only there too
    n = model.n_states
    every = int(np.sum(sol.optimal.all(axis=1)))
    for pol, text in ((np.full(n, -1), "?"), (sol.Q.argmin(1), None)):
        tsv = "state\taction\n" + "".join(
            f"{x}\t{text if text else model.actions[pol[x]]}\n" for x in range(n))
        ref = json.loads(cli("score", GRID, "-", "--json", stdin=tsv).stdout)
        mine = mdpm.score(model, pol)
        assert mine["all"] == pytest.approx(ref["all"]) == pytest.approx(every / n)


@pytest.mark.parametrize("store", ["pairs", "states"])
def test_export_c_as_cli(store, tmp_path):
    met = mdpm.compile(mdpm.Model.read(GRID), store=store, precision="u8")
    p = _save(met, tmp_path)
    assert mdpm.load(p).export_c() == cli("export-c", p).stdout
    assert met.export_c(name="grid_metric", source=p) == cli("export-c", p, "--name", "grid_metric").stdout
    odd = os.path.join(tmp_path, "9 lives*/.mdpm")
    os.makedirs(os.path.dirname(odd))
    met.save(odd)
    assert mdpm.load(odd).export_c() == cli("export-c", odd).stdout
    for bad in ("int", "_x", "9a", "a-b"):
        with pytest.raises(ValueError, match="C identifier"):
            met.export_c(name=bad)


# ------------------------------------------------------------------ types

def test_all_shadows_no_builtin():
    assert not set(mdpm.__all__) & set(dir(builtins))
    for name in mdpm.__all__:
        assert hasattr(mdpm, name), name


def test_stub_matches_extension():
    pkg = os.path.dirname(mdpm.__file__)
    src = os.path.join(ROOT, "python", "mdpm")
    assert os.path.exists(os.path.join(src, "py.typed"))
    tree = ast.parse(open(os.path.join(src, "_mdpm.pyi")).read())
    stub = {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    stub |= {t.id for n in tree.body if isinstance(n, (ast.AnnAssign,)) for t in [n.target]}
    real = {k for k in dir(mdpm._mdpm) if not k.startswith("__")}
    assert stub == real, (stub ^ real)
    # the package's own stub-less module is annotated: every public function
    import inspect
    for name in mdpm.__all__:
        obj = getattr(mdpm, name)
        if inspect.isfunction(obj):
            assert "return" in obj.__annotations__, name
    assert os.path.exists(os.path.join(pkg, "py.typed")), "py.typed is not built with the package"


# ----------------------------------------------------------------- convert

def test_convert_as_cli(tmp_path):
    model = mdpm.Model.read(GRID)
    met = mdpm.compile(model, precision="f32")
    src = _save(met, tmp_path)
    cli("convert", src, "-o", tmp_path / "s.mdpm", "--store", "states", "--model", GRID)
    states = met.convert("states", model=model)
    assert states.data == (tmp_path / "s.mdpm").read_bytes() and states.info["store"] == "states"
    cli("convert", tmp_path / "s.mdpm", "-o", tmp_path / "p.mdpm", "--store", "pairs", "--precision", "u8")
    assert states.convert("pairs", precision="u8").data == (tmp_path / "p.mdpm").read_bytes()
    # a user ground distance goes along (as a file or an array)
    n = model.n_states
    g = np.random.default_rng(2).random((n, n))
    g = np.round((g + g.T) / 2, 6)
    np.fill_diagonal(g, 0)
    gf = tmp_path / "g.tsv"
    gf.write_text("".join(f"{x} {y} {g[x, y]!r}\n" for x in range(n) for y in range(x + 1, n)))
    mg = mdpm.compile(model, ground=g)
    gsrc = os.path.join(tmp_path, "g.mdpm")
    mg.save(gsrc)
    cli("convert", gsrc, "-o", tmp_path / "gs.mdpm", "--store", "states", "--model", GRID, "--ground", gf)
    ref = (tmp_path / "gs.mdpm").read_bytes()
    assert mg.convert("states", model=model, ground=gf).data == ref
    assert mg.convert("states", model=model, ground=g).data == ref
    with pytest.raises(ValueError, match="user ground"):
        mg.convert("states", model=model)
    with pytest.raises(mdpm.Error, match="hash differs"):
        met.convert("states", model=mdpm.Model(model.P, model.R))
    with pytest.raises(ValueError, match="needs the model"):
        met.convert("states")


# ------------------------------------------------------- scikit-learn, joblib

def test_metric_classifier_sklearn():
    from sklearn.base import clone, is_classifier
    from sklearn.model_selection import GridSearchCV, cross_val_score
    model = mdpm.Model.read(GRID)
    met = mdpm.compile(model)
    sol = mdpm.solve(model, details=True)
    X = np.arange(model.n_states).reshape(-1, 1)
    y = sol.Q.argmax(axis=1)
    demo = np.array([[0, y[0]], [5, y[5]], [10, y[10]], [15, y[15]]])
    clf = mdpm.MetricClassifier(met, sigma=0.2).fit(demo[:, :1], demo[:, 1])
    # the adapter is Metric.classify / policy, nothing else
    assert np.array_equal(clf.predict_proba(X), met.classify(demo, sigma=0.2))
    assert np.array_equal(clf.predict(X), met.policy(demo, sigma=0.2))
    assert clf.classes_.tolist() == list(range(model.n_actions)) and is_classifier(clf)
    # a bandwidth too small to reach: ties (-1) where argmax would guess
    tied = mdpm.MetricClassifier(met, sigma=1e-4).fit(demo[:, :1], demo[:, 1])
    assert np.array_equal(tied.predict(X), met.policy(demo, sigma=1e-4))
    assert -1 in tied.predict(X)
    c2 = clone(clf)
    assert c2.get_params()["sigma"] == 0.2 and c2.metric.data == met.data and c2.metric is not met
    # cross-validation by hand, against sklearn's: the same folds, the same scores
    from sklearn.model_selection import KFold
    folds = KFold(4, shuffle=True, random_state=0)
    scores = cross_val_score(mdpm.MetricClassifier(met, sigma=0.2), X, y, cv=folds)
    mine = []
    for tr, te in folds.split(X, y):
        pol = met.policy(np.stack([tr, y[tr]], axis=1), sigma=0.2)
        mine.append(np.mean(pol[te] == y[te]))
    assert np.allclose(scores, mine)
    gs = GridSearchCV(mdpm.MetricClassifier(met), {"sigma": [0.01, 0.2, 1.0]}, cv=folds).fit(X, y)
    assert gs.best_params_["sigma"] in (0.01, 0.2, 1.0)
    with pytest.raises(ValueError, match="state indices"):
        clf.predict([[16]])


def _metric_bytes(met):
    return met.data


def test_joblib_processes():
    import joblib
    model = mdpm.Model.read(GRID)
    mets = [mdpm.compile(model, gamma=g) for g in (0.5, 0.8)]
    got = joblib.Parallel(n_jobs=2, backend="loky")(joblib.delayed(_metric_bytes)(m) for m in mets)
    assert got == [m.data for m in mets]
    got = joblib.Parallel(n_jobs=2, backend="loky")(
        joblib.delayed(mdpm.compile)(model, gamma=g) for g in (0.5, 0.8))
    assert [m.data for m in got] == [m.data for m in mets]


def test_sparse_rewards_per_action_list():
    n, m = 5, 3
    P, _ = random_dense(11, n, m, branch=0.6)
    Rfull = np.random.default_rng(5).uniform(-2, 2, (n, m, n)) * (P > 0)
    dense = mdpm.Model(P, Rfull)
    per_action = mdpm.Model([sp.csr_matrix(P[:, a, :]) for a in range(m)],
                            [sp.coo_matrix(Rfull[:, a, :]) for a in range(m)])
    assert np.array_equal(per_action.R, dense.R) and np.array_equal(per_action.P, dense.P)
    # a sparse R with a zero where P has an entry: reward 0 there
    Rhole = Rfull.copy()
    s, a, t = map(int, np.argwhere(P > 0)[0])
    Rhole[s, a, t] = 0
    got = mdpm.Model(sp.csr_matrix(P.reshape(n * m, n)), sp.csr_matrix(Rhole.reshape(n * m, n)))
    assert got.R[s, a, t] == 0 and np.array_equal(got.R, mdpm.Model(P, Rhole).R)
