# SPDX-License-Identifier: MIT
"""Tests of the Python package (docs/python.md), run by `meson test python`.

The answers come from elsewhere: the `mdpm` command on the same model and
options (byte-equal files, equal dumps), an independent SciPy implementation
of the metric (tests/ref/mdpm_ref.py), Eqs. (5)-(6) evaluated in numpy, the
Bellman equation, and files written by hand.
"""

import gc
import os
import re
import signal
import subprocess
import sys
import textwrap
import threading
import time
import warnings

import numpy as np
import pytest

import mdpm

ROOT = os.environ.get("MDPM_SOURCE_ROOT", os.path.join(os.path.dirname(__file__), "..", ".."))
CLI = os.environ.get("MDPM", os.path.join(ROOT, "build", "tools", "mdpm"))
EX = os.path.join(ROOT, "examples")
GRID = os.path.join(EX, "grid.mdp")
FIG1 = os.path.join(EX, "fig1.mdp")
BAD_ROW = os.path.join(ROOT, "tests", "data", "models", "bad-row.mdp")
sys.path.insert(0, os.path.join(ROOT, "tests", "ref"))


def cli(*args, check=True):
    r = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"mdpm {' '.join(map(str, args))}: {r.returncode}\n{r.stderr}")
    return r


def dump(path, what):
    """`mdpm dump` values as strings keyed by index tuples."""
    lines = cli("dump", path, "--" + what).stdout.splitlines()[1:]
    return {tuple(int(v) for v in ln.split("\t")[:-1]): ln.split("\t")[-1] for ln in lines}


@pytest.fixture(scope="module")
def rand8(tmp_path_factory):
    """A random 8-state, 3-action model from `mdpm gen` (rewards included)."""
    p = tmp_path_factory.mktemp("m") / "r8.mdp"
    cli("gen", "random", "--states", 8, "--actions", 3, "--seed", 5, "-o", p)
    return str(p)


def random_arrays(seed, n, m, branch=0.5):
    rng = np.random.default_rng(seed)
    P = np.zeros((n, m, n))
    for s in range(n):
        for a in range(m):
            k = max(1, int(branch * n))
            succ = rng.choice(n, size=k, replace=False)
            w = rng.random(k) + 0.05
            P[s, a, succ] = w / w.sum()
    R = rng.uniform(-1, 1, (n, m))
    return P, R


# ------------------------------------------------------------ the CLI

CASES = [
    dict(),
    dict(gamma=0.8, reward_weight=0.3, ground="zero-one", precision="u16"),
    dict(gamma=0.9, ground_weight=0.0, reward_weight=1.0),
    dict(gamma=0.7, ground_weight=0.2, tol=1e-4, precision="u8", max_iter=5),
    dict(gamma=1.0, max_iter=3),
]


def flags(kw):
    out = []
    for k, v in kw.items():
        out += ["--" + k.replace("_", "-"), v]
    return out


@pytest.mark.parametrize("case", range(len(CASES)))
@pytest.mark.parametrize("which", ["grid", "fig1", "rand8"])
def test_compile_equals_cli(which, case, rand8, tmp_path):
    path = {"grid": GRID, "fig1": FIG1, "rand8": rand8}[which]
    kw = dict(CASES[case])
    kw.setdefault("precision", "f32")
    out = tmp_path / "cli.mdpm"
    cli("compile", path, "-o", out, "--quiet", *flags(kw))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mdpm.ConvergenceWarning)
        met = mdpm.compile(mdpm.Model.read(path), **kw)
    # the same file, byte for byte (names, model hash, parameters, values)
    assert met.data == out.read_bytes()
    st, pr = dump(out, "states"), dump(out, "pairs")
    n, m = met.shape
    assert len(st) == n * n and len(pr) == (n * m) ** 2
    for (x, y), v in st.items():
        assert "%.9g" % met.states[x, y] == v
    for (x, a, y, b), v in pr.items():
        assert "%.9g" % met.pairs[x, a, y, b] == v


def test_info_matches_inspect(tmp_path):
    out = tmp_path / "g.mdpm"
    cli("compile", GRID, "-o", out, "--quiet", "--precision", "f32")
    import json
    j = json.loads(cli("inspect", out, "--json").stdout)
    info = mdpm.compile(GRID).info
    for k in ("gamma", "ground_weight", "reward_weight", "tol", "iterations", "last_change",
              "bound", "converged", "precision", "ground"):
        assert info[k] == j[k], k
    assert info["model_hash"] == int(j["model_hash"], 16)
    assert info["n_states"] == j["states"] and info["n_actions"] == j["actions"]
    assert info["lps_solved"] > 0


def test_ground_file_and_array(rand8, tmp_path):
    model = mdpm.Model.read(rand8)
    n = model.n_states
    rng = np.random.default_rng(1)
    g = rng.random((n, n))
    g = np.round((g + g.T) / 2, 6)
    np.fill_diagonal(g, 0)
    gf = tmp_path / "g.tsv"
    gf.write_text("".join(f"{x} {y} {g[x, y]!r}\n" for x in range(n) for y in range(x + 1, n)))
    out = tmp_path / "cli.mdpm"
    cli("compile", rand8, "-o", out, "--quiet", "--precision", "f32", "--ground", gf)
    assert mdpm.compile(model, ground=str(gf)).data == out.read_bytes()
    assert mdpm.compile(model, ground=g).data == out.read_bytes()
    # the library's own hops distance as an array gives the hops metric
    h = mdpm.ground_distance(model, "hops")
    a, b = mdpm.compile(model, ground=h), mdpm.compile(model, ground="hops")
    assert np.array_equal(a.pairs, b.pairs) and a.info["ground"] == "file"


def test_threads_bit_identical(rand8):
    a = mdpm.compile(rand8, threads=1)
    b = mdpm.compile(rand8, threads=2)
    c = mdpm.compile(rand8, solver="reference")
    assert a.data == b.data
    assert np.max(np.abs(a.pairs - c.pairs)) < 1e-6


def test_solver_auto(tmp_path, rand8):
    """solver="auto" (the default, as mdpm compile's): pi on a chain whose
    rows reach 3 or more states, fast on several actions; the CLI's bytes
    either way, and info["solver"] names the solver that ran."""
    chain = tmp_path / "chain.mdp"
    cli("gen", "random", "--states", 40, "--actions", 1, "--branch", "0.08:0.15", "--seed", 3, "-o", chain)
    for model, picked in ((str(chain), "pi"), (rand8, "fast")):
        met = mdpm.compile(model, precision="u16")
        assert met.info["solver"] == picked and met.info["policy_iteration"] == (picked == "pi")
        assert met.data == mdpm.compile(model, precision="u16", solver=picked).data
        out = tmp_path / "cli.mdpm"
        cli("compile", model, "-o", out, "--quiet")
        assert met.data == out.read_bytes()
        j = json_of(cli("inspect", out, "--json").stdout)
        assert j["solver"] == ("pi" if picked == "pi" else "fast-or-reference")
        assert mdpm.Metric(out.read_bytes()).info["solver"] == j["solver"]
    assert mdpm.compile(rand8, solver="reference").info["solver"] == "reference"


def json_of(text):
    import json
    return json.loads(text)


def test_threads_env(rand8, monkeypatch):
    """MDPM_THREADS is the default count (threads=None); anything but 1..256 is refused."""
    monkeypatch.setenv("MDPM_THREADS", "1")
    a = mdpm.compile(rand8)
    monkeypatch.setenv("MDPM_THREADS", "3")
    assert mdpm.compile(rand8).data == a.data
    for bad in ("0", "257", "two", "-1", " 2"):
        monkeypatch.setenv("MDPM_THREADS", bad)
        with pytest.raises(ValueError, match="MDPM_THREADS='%s' is not a thread count" % re.escape(bad)):
            mdpm.compile(rand8)
        assert mdpm.compile(rand8, threads=2).data == a.data  # threads= does not read it


# ----------------------------------------------- an independent metric

@pytest.mark.parametrize("seed,n,m,kw", [
    (11, 5, 2, dict()),
    (12, 6, 3, dict(ground_weight=0.0, reward_weight=1.0)),   # rl_metrics' lax metric
    (13, 5, 3, dict(gamma=0.8, reward_weight=0.5, ground="zero-one")),
])
def test_metric_against_scipy_reference(seed, n, m, kw):
    import mdpm_ref
    P, R = random_arrays(seed, n, m)
    model = mdpm.Model(P, R)
    met = mdpm.compile(model, tol=1e-7, **kw)
    ref = mdpm_ref.Model(P=np.transpose(P, (1, 0, 2)).copy(),
                         R=np.repeat(np.transpose(R)[:, :, None], n, axis=2))
    res = mdpm_ref.compute_metric(ref, tol=1e-7, **kw)
    assert res.D.shape == met.pairs.shape
    # both within 1e-7 of d* (bound), f32 storage adds 2^-24 relative
    assert np.max(np.abs(met.states - res.d)) < 1e-5
    assert np.max(np.abs(met.pairs - res.D)) < 1e-5
    assert np.max(np.abs(met.pairs)) > 0.05   # not a degenerate model


# --------------------------------------------- arrays and Cassandra files

def cassandra(P, R, states=None, actions=None, discount=None):
    """A Cassandra MDP file written here, independently of the library."""
    n, m, _ = P.shape
    out = []
    if discount is not None:
        out.append(f"discount: {discount!r}")
    out.append("values: reward")
    out.append("states: " + (" ".join(states) if states else str(n)))
    out.append("actions: " + (" ".join(actions) if actions else str(m)))
    for s in range(n):
        for a in range(m):
            for t in range(n):
                if P[s, a, t]:
                    out.append(f"T: {a} : {s} : {t} {float(P[s, a, t])!r}")
            if R is not None:
                out.append(f"R: {a} : {s} : * : * {float(R[s, a])!r}")
    return "\n".join(out) + "\n"


def test_arrays_equal_cassandra_file(tmp_path):
    P, R = random_arrays(3, 7, 3)
    names = [f"s{i}" for i in range(7)], ["left", "right", "stay"]
    f = tmp_path / "m.mdp"
    f.write_text(cassandra(P, R, *names, discount=0.9))
    a = mdpm.Model(P, R, states=names[0], actions=names[1], discount=0.9)
    b = mdpm.Model.read(f)
    assert np.array_equal(a.P, b.P) and np.array_equal(a.R, b.R) and np.array_equal(a.r, b.r)
    assert a.states == b.states == names[0] and a.actions == b.actions == names[1]
    assert a.discount == b.discount == 0.9
    ma, mb = mdpm.compile(a, reward_weight=0.2), mdpm.compile(b, reward_weight=0.2)
    assert np.array_equal(ma.states, mb.states) and np.array_equal(ma.pairs, mb.pairs)
    # and the CLI on that file
    out = tmp_path / "m.mdpm"
    cli("compile", f, "-o", out, "--quiet", "--precision", "f32", "--reward-weight", 0.2)
    assert mb.data == out.read_bytes()
    # the model written back reads back the same
    c = mdpm.Model.parse(a.to_string())
    assert np.array_equal(c.P, a.P) and np.array_equal(c.R, a.R) and c.discount == 0.9
    a.write(tmp_path / "w.mdp")
    assert np.array_equal(mdpm.Model.read(tmp_path / "w.mdp").P, a.P)


def test_reward_shapes():
    P, R = random_arrays(4, 4, 2)
    n, m = 4, 2
    full = mdpm.Model(P, np.repeat(R[:, :, None], n, axis=2))
    assert np.array_equal(mdpm.Model(P, R).R, full.R)
    rs = np.arange(n, dtype=float)
    assert np.array_equal(mdpm.Model(P, rs).R[:, 1, 2], rs)
    assert np.allclose(mdpm.Model(P, rs).r, np.repeat(rs[:, None], m, axis=1))
    assert np.all(mdpm.Model(P).R == 0)
    # rows renormalized as the reader does: 1 + 1e-6 is accepted
    Q = P.copy()
    Q[0, 0] *= 1 + 1e-6
    assert abs(mdpm.Model(Q).P[0, 0].sum() - 1) < 1e-15
    # integer P (point masses) converted
    I = np.zeros((3, 1, 3), dtype=int)
    I[[0, 1, 2], 0, [1, 2, 0]] = 1
    assert mdpm.Model(I).P.dtype == np.float64


# ---------------------------------------------------------- save/load

def test_save_load_views(tmp_path):
    met = mdpm.compile(GRID)
    f = tmp_path / "g.mdpm"
    met.save(f)
    back = mdpm.load(f)
    assert back.data == met.data
    assert np.array_equal(back.states, met.states) and np.array_equal(back.pairs, met.pairs)
    assert back.state_names == met.state_names and back.state_names[0] == "r0c0"
    assert back.info["iterations"] == met.info["iterations"]
    n, m = met.shape
    sv, pv = back.state_values, back.pair_values
    # views of the file's bytes, read-only, no copy
    assert sv.base is back.data and pv.base is back.data
    assert not sv.flags.writeable and not pv.flags.writeable
    assert not back.states.flags.writeable
    with pytest.raises(ValueError):
        back.states[0, 1] = 1
    iu = np.triu_indices(n, 1)
    assert np.array_equal(sv.astype(np.float64), back.states[iu])
    N = n * m
    D = back.pairs.reshape(N, N)
    assert np.array_equal(pv.astype(np.float64), D[np.triu_indices(N, 1)])
    # decoded once
    assert back.states is back.states and back.pairs is back.pairs
    # u16: the stored integers times the scale
    q = mdpm.compile(GRID, precision="u16")
    assert q.state_values.dtype == np.uint16
    assert np.allclose(q.state_values * q.info["state_scale"], q.states[iu], rtol=0, atol=1e-12)


@pytest.mark.parametrize("precision", ["f32", "u16", "u8"])
@pytest.mark.parametrize("which", ["grid", "rand8", "ground"])
def test_states_store(which, precision, rand8, tmp_path):
    """compile(store="states") is `mdpm compile --store states`; a loaded
    states-store file decodes D as `mdpm dump --pairs` does, within the
    file's d_error of the pairs store, and learns as the CLI does from it."""
    import json
    path, kw, extra = (rand8 if which != "grid" else GRID), {}, []
    if which == "rand8":
        kw, extra = dict(reward_weight=0.3), ["--reward-weight", 0.3]
    elif which == "ground":   # a user ground distance, stored quantized
        model = mdpm.Model.read(rand8)
        g = np.random.default_rng(2).random((8, 8))
        g = np.round((g + g.T) / 2, 6)
        np.fill_diagonal(g, 0)
        gf = tmp_path / "g.tsv"
        gf.write_text("".join(f"{x} {y} {g[x, y]!r}\n" for x in range(8) for y in range(x + 1, 8)))
        kw, extra = dict(ground=g), ["--ground", gf]
    sf, pf = tmp_path / "s.mdpm", tmp_path / "p.mdpm"
    cli("compile", path, "-o", sf, "--quiet", "--precision", precision, "--store", "states", *extra)
    cli("compile", path, "-o", pf, "--quiet", "--precision", precision, *extra)
    met = mdpm.compile(path, precision=precision, store="states", **kw)
    assert met.data == sf.read_bytes()
    assert mdpm.compile(path, precision=precision, **kw).data == pf.read_bytes()
    st, pa = mdpm.load(sf), mdpm.load(pf)
    assert st.info["store"] == "states" and pa.info["store"] == "pairs"
    assert "d_error" not in pa.info
    j = json.loads(cli("inspect", sf, "--json").stdout)
    assert j["store"] == "states"
    for k in ("max_support", "successors", "workspace_bytes"):
        assert st.info[k] == j[k], k
    for k in ("prob_tv", "d_error"):   # inspect prints %.9g
        assert float("%.9g" % st.info[k]) == j[k], k
    assert st.pair_values is None and st.state_values is not None
    # d* is stored alike; D decodes as `mdpm dump --pairs` of the file
    assert np.array_equal(st.states, pa.states)
    n, m = st.shape
    pr = dump(sf, "pairs")
    assert len(pr) == (n * m) ** 2
    for (x, a, y, b), v in pr.items():
        assert "%.9g" % st.pairs[x, a, y, b] == v
    # within the stated bound of the compiled D, which the pairs store
    # holds up to its own rounding (scale / 2, or 2^-24 relative at f32;
    # plus a few float roundings of the derivation, docs/runtime.md)
    quant = pa.info["pair_scale"] / 2 if precision != "f32" else 0.0
    slack = quant + 4 * 2.0 ** -24 * max(1.0, pa.pairs.max())
    err = np.abs(st.pairs - pa.pairs).max()
    assert err <= st.info["d_error"] + slack, (err, st.info["d_error"], slack)
    # learning from the states file: the CLI's answers from the same file
    demo = [(0, 1), (3, 2), (3, 2), (6, 0)]
    d = tmp_path / "d.demo"
    write_demo(d, demo)
    pi = st.classify(demo, sigma=0.3)
    lines = cli("classify", sf, d, "--sigma", 0.3).stdout.splitlines()[1:]
    assert [ln.split("\t")[2:] for ln in lines] == [["%.12g" % v for v in row] for row in pi]
    assert np.array_equal(st.policy(demo), cli_policy(sf, d))
    for strat in ("eer", "variance", "runtime"):
        lines = cli("query", sf, d, "--strategy", strat, "--top", 4).stdout.splitlines()
        assert [f"{x}\t{v:.9g}" for x, v in st.query(demo, strategy=strat, top=4, scores=True)] == lines
    # the same bytes give a states Metric too, and a damaged one is refused
    assert mdpm.Metric(sf.read_bytes()).info["store"] == "states"
    bad = bytearray(sf.read_bytes())
    bad[-3] ^= 0x10
    with pytest.raises(mdpm.Error):
        mdpm.Metric(bytes(bad))


def test_states_store_threads():
    """One states-store Metric used from several threads at once gives the
    serial answers (the solver's workspace is shared: uses take turns)."""
    met = mdpm.compile(GRID, store="states")
    demo = [(0, 1), (5, 3), (10, 2)]
    want = met.classify(demo, sigma=0.2)
    D = met.pairs.tobytes()
    errors = []

    def work():
        try:
            for _ in range(20):
                assert np.array_equal(met.classify(demo, sigma=0.2), want)
                assert met._f.pairs() == D   # a fresh decode from the shared view
        except Exception as e:   # noqa: BLE001 -- reported below
            errors.append(e)
    ths = [threading.Thread(target=work) for _ in range(4)]
    for t in ths:
        t.start()
    for t in ths:
        t.join()
    assert not errors, errors


def test_save_is_atomic(tmp_path):
    met = mdpm.compile(FIG1)
    with pytest.raises(OSError):
        met.save(tmp_path / "no" / "such" / "dir.mdpm")
    f = tmp_path / "keep.mdpm"
    f.write_bytes(b"old")
    os.chmod(tmp_path, 0o500)
    try:
        if os.geteuid() != 0:   # root may write anyway
            with pytest.raises(OSError):
                met.save(f)
            assert f.read_bytes() == b"old"
    finally:
        os.chmod(tmp_path, 0o700)
    met.save(f)
    assert f.read_bytes() == met.data


# ------------------------------------------------------------ learning

def write_demo(path, demo):
    path.write_text("".join(f"{s} {a}\n" for s, a in demo))


DEMO = [(0, 1), (5, 3), (5, 3), (10, 2), (15, 0), (3, 1)]


def eq56(met, demo, sigma, alpha):
    """Eqs. (5)-(6) in numpy from the decoded D."""
    n, m = met.shape
    nhat = np.full((n, m), alpha)
    for s, a in demo:
        nhat += np.exp(-met.pairs[:, :, s, a] / sigma)
    return nhat / nhat.sum(axis=1, keepdims=True)


def test_classify(tmp_path):
    met = mdpm.compile(GRID)
    f, d = tmp_path / "g.mdpm", tmp_path / "g.demo"
    met.save(f)
    write_demo(d, DEMO)
    for sigma in (0.05, 0.2, 1.0):
        pi = met.classify(DEMO, sigma=sigma)
        assert pi.shape == met.shape
        assert np.max(np.abs(pi - eq56(met, DEMO, sigma, 1e-3))) < 1e-12
        lines = cli("classify", f, d, "--sigma", sigma).stdout.splitlines()[1:]
        assert len(lines) == met.n_states
        for x, ln in enumerate(lines):
            cols = ln.split("\t")
            assert cols[2:] == ["%.12g" % v for v in pi[x]]
    # sigma auto: the CLI's choice, printed as the shortest text that reads
    # back as the same double
    r = cli("classify", f, d, "--sigma", "auto")
    chosen = float(re.search(r"sigma auto = (\S+)", r.stderr).group(1))
    s, ll = met.sigma_auto(DEMO)
    assert s == chosen and np.isfinite(ll)
    c = met.sigma_auto(DEMO, details=True)
    assert c["sigma"] == s and c["loo_loglik"] == ll and c["loo_sigma"] in mdpm.SIGMA_GRID
    # the rule of docs/runtime.md: the grid choice raised to the spacing
    # (here under half of the states are demonstrated: no halving)
    assert c["halved"] == 0 and s == max(c["loo_sigma"], c["floor"])
    assert np.array_equal(met.classify(DEMO, sigma="auto"), met.classify(DEMO, sigma=s))
    # an empty demonstration: the grid's largest value, a uniform posterior
    assert met.sigma_auto([])[0] == max(mdpm.SIGMA_GRID)
    assert np.array_equal(met.classify([]), np.full(met.shape, 1 / met.n_actions))
    # names, arrays and tuples are the same demonstration
    named = [(met.state_names[s], met.action_names[a]) for s, a in DEMO]
    assert np.array_equal(met.classify(named, sigma=0.2), met.classify(np.array(DEMO), sigma=0.2))


def cli_policy(f, d, *flags):
    """`mdpm classify`'s action column, '?' read as -1."""
    lines = cli("classify", f, d, *flags).stdout.splitlines()[1:]
    return np.array([-1 if ln.split("\t")[1] == "?" else int(ln.split("\t")[1]) for ln in lines])


def test_policy_ties(tmp_path):
    met = mdpm.compile(GRID)
    f, d = tmp_path / "g.mdpm", tmp_path / "g.demo"
    met.save(f)
    for demo, flags in ((DEMO, ("--sigma", 0.2)), (DEMO, ()), ([(0, 1)], ("--sigma", 0.01)),
                        ([], ()), ([(0, 1), (0, 2)], ("--sigma", 0.5))):
        write_demo(d, demo)
        sigma = flags[1] if flags else None  # None: the file's learner, as no flags
        pol = met.policy(demo, sigma=sigma)
        assert pol.dtype == np.int64 and pol.shape == (met.n_states,)
        assert np.array_equal(pol, cli_policy(f, d, *flags))
        if sigma is None:
            continue  # the file's learner also breaks hops ties (mdpm_learner_decision): the CLI's above
        # independently: -1 exactly where the top of pi is shared within 1e-12
        # by actions that differ in effect (D > 0 between the first and another)
        pi = met.classify(demo, sigma=sigma)
        top = pi >= pi.max(1, keepdims=True) - 1e-12
        D = met.pairs
        one = np.array([all(D[x, np.argmax(top[x]), x, a] == 0 for a in np.nonzero(top[x])[0])
                        for x in range(met.n_states)])
        tie = (top.sum(1) > 1) & ~one
        assert np.array_equal(pol == -1, tie)
        assert np.array_equal(pol[~tie], pi.argmax(1)[~tie])  # argmax: the first top action
    # both kinds occur above: no demonstration in reach, and a state shown
    # two actions equally often
    assert (met.policy([(0, 1)], sigma=0.01) == -1).sum() > 1
    assert met.policy([(0, 1), (0, 2)], sigma=0.5)[0] == -1
    # and the absorbing goal 15, whose actions are equivalent (D((15,a),(15,b))
    # = 0): an exact tie however it was demonstrated, but one action in effect,
    # so the first is printed, not -1
    assert np.all(met.pairs[15, :, 15, :] == 0)
    pol = met.policy(DEMO, sigma=0.2)
    pi = met.classify(DEMO, sigma=0.2)
    assert np.all(pi[15] == pi[15, 0]) and pol[15] == 0 and (pol[:15] >= 0).all()


def test_query(tmp_path):
    met = mdpm.compile(GRID)
    f, d = tmp_path / "g.mdpm", tmp_path / "g.demo"
    met.save(f)
    write_demo(d, DEMO)
    # the default strategy is the CLI's default, with the file's learner
    assert mdpm.QUERY_DEFAULT == "eer"
    assert met.query(DEMO) == int(cli("query", f, d).stdout)
    assert set(mdpm.STRATEGIES) >= {"eer", "variance", "random", "biased", "permutation", "runtime"}
    for strat in mdpm.STRATEGIES:
        for seed in (1, 7):
            for flags, sig in ((("--sigma", 0.2), 0.2), ((), None), (("--sigma", "auto"), "auto")):
                want = int(cli("query", f, d, "--strategy", strat, "--seed", seed, *flags).stdout)
                assert met.query(DEMO, strategy=strat, seed=seed, sigma=sig) == want, strat
            # --top K: the same states and the printed scores
            for k in (1, 5, 40):
                lines = cli("query", f, d, "--strategy", strat, "--seed", seed, "--top", k,
                            "--sigma", 0.2).stdout.splitlines()
                got = met.query(DEMO, strategy=strat, seed=seed, sigma=0.2, top=k, scores=True)
                assert [f"{x}\t{v:.9g}" for x, v in got] == lines, (strat, k)
                assert met.query(DEMO, strategy=strat, seed=seed, sigma=0.2, top=k) == \
                    [x for x, _ in got]
    # an empty demonstration, every strategy, as `mdpm query` (sigma auto
    # gives the grid's largest value)
    write_demo(d, [])
    for strat in mdpm.STRATEGIES:
        lines = cli("query", f, d, "--strategy", strat, "--top", 3).stdout.splitlines()
        assert [f"{x}\t{v:.9g}" for x, v in met.query([], strategy=strat, top=3, scores=True)] == lines
    assert met.query([]) == int(cli("query", f, d).stdout)
    write_demo(d, DEMO)
    # the single query is the first of top K; scores=True alone is a pair
    x, v = met.query(DEMO, scores=True)
    assert x == met.query(DEMO) == met.query(DEMO, top=3)[0]
    # top K of variance: ranked by summed posterior variance
    top = met.query(DEMO, strategy="variance", top=4, sigma=0.2)
    assert top[0] == met.query(DEMO, strategy="variance", sigma=0.2) and len(set(top)) == 4
    pi = eq56(met, DEMO, 0.2, 1e-3)
    n, m = met.shape
    nhat = np.full((n, m), 1e-3)
    for s, a in DEMO:
        nhat += np.exp(-met.pairs[:, :, s, a] / 0.2)
    var = (1 - (pi ** 2).sum(1)) / (nhat.sum(1) + 1)
    # the demonstrated states are not eligible while others remain
    shown = {s for s, _ in DEMO}
    order = [x for x in np.argsort(-var, kind="stable") if x not in shown]
    assert order[:4] == top
    # eer: the score is the drop of the expected misclassified count,
    # recomputed here from Eqs. (5)-(6) in numpy for the best state
    (x, score), = met.query(DEMO, sigma=0.2, top=1, scores=True)
    err = lambda p: (1 - p.max(1)).sum()
    expect = sum(pi[x, a] * err(eq56(met, DEMO + [(x, a)], 0.2, 1e-3)) for a in range(m))
    assert score == pytest.approx(err(pi) - expect, rel=1e-9, abs=1e-12)


# --------------------------------------------------------------- solve

def test_solve(tmp_path):
    model = mdpm.Model.read(GRID)
    Q = mdpm.solve(model, gamma=0.9)
    lines = cli("solve", GRID, "--gamma", 0.9).stdout.splitlines()[1:]
    m = model.n_actions
    for x, ln in enumerate(lines):
        q = [float(v) for v in ln.split("\t")[2:2 + m]]
        assert np.allclose(Q[x], q, rtol=1e-11, atol=1e-11)
    # the Bellman equation, independently
    V = Q.max(axis=1)
    assert np.max(np.abs(Q - (model.r + 0.9 * model.P @ V))) < 1e-9
    # gamma None: the model's discount (0.95 in grid.mdp)
    assert np.allclose(mdpm.solve(model), mdpm.solve(model, gamma=0.95))
    with pytest.raises(ValueError, match="gamma"):
        mdpm.solve(model, gamma=1.0)


# --------------------------------------------------------------- errors

def test_parse_error_like_cli(tmp_path):
    with pytest.raises(mdpm.ParseError) as e:
        mdpm.Model.read(BAD_ROW)
    err = e.value
    assert isinstance(err, mdpm.Error) and isinstance(err, ValueError)
    assert (err.file, err.line, err.column) == (BAD_ROW, 6, 1)
    assert "sum to 0.9" in err.message and err.code == -3
    r = cli("compile", BAD_ROW, "-o", tmp_path / "x", check=False)
    assert r.returncode == 2 and str(err) == r.stderr.strip()
    with pytest.raises(mdpm.ParseError) as e:
        mdpm.Model.parse("states: 2\nactions: 1\nT: 0 : 0 : 5 1.0\n", filename="inline")
    assert e.value.file == "inline" and e.value.line == 3 and e.value.column > 1
    with pytest.raises(FileNotFoundError):
        mdpm.Model.read(tmp_path / "missing.mdp")


@pytest.mark.parametrize("P,R,kw,exc,msg", [
    (np.ones((2, 1, 2)) * 0.4, None, {}, ValueError, "sums to 0.8"),
    (np.array([[[1.5, -0.5]], [[0, 1]]]), None, {}, ValueError, "is not a probability"),
    (np.array([[[np.nan, 1]], [[0, 1]]]), None, {}, ValueError, "is not a probability"),
    (np.ones((2, 2)), None, {}, ValueError, "shape"),
    (np.ones((2, 1, 3)) / 3, None, {}, ValueError, "shape"),
    (np.eye(2)[:, None, :], np.array([np.inf, 0]), {}, ValueError, "not finite"),
    (np.eye(2)[:, None, :], np.ones((3, 3)), {}, ValueError, "R must have shape"),
    (np.eye(2)[:, None, :], None, dict(states=["a", "a"]), ValueError, "duplicate"),
    (np.eye(2)[:, None, :], None, dict(states=["a"]), ValueError, "1 given for 2"),
    (np.eye(2)[:, None, :], None, dict(states="ab"), TypeError, "single string"),
    (np.eye(2)[:, None, :], None, dict(states=["a", 3]), TypeError, "must be a str"),
    (np.eye(2)[:, None, :], None, dict(states=["a", "b\x1b[2J"]), ValueError, "state name"),
    (np.array([["x", "y"]]), None, {}, TypeError, "real numbers"),
    (np.eye(2)[:, None, :], None, dict(discount=2.0), ValueError, "discount"),
])
def test_model_errors(P, R, kw, exc, msg):
    with pytest.raises(exc, match=re.escape(msg)):
        mdpm.Model(P, R, **kw)


@pytest.mark.parametrize("kw,exc,msg", [
    (dict(gamma=1.5), ValueError, "gamma must be in [0, 1], got 1.5"),
    (dict(gamma="0.9"), TypeError, "gamma must be a number"),
    (dict(ground_weight=0.6, reward_weight=0.6), ValueError, "must not exceed 1"),
    (dict(tol=-1), ValueError, "tolerance must be"),
    (dict(precision="f16"), ValueError, "precision must be f32, u16 or u8"),
    (dict(threads=0), ValueError, "threads must be from 1 to 256"),
    (dict(max_iter=-1), ValueError, "max_iter"),
    (dict(solver="magic"), ValueError, "solver"),
    (dict(progress=3), TypeError, "progress"),
    (dict(ground=np.zeros((3, 3))), ValueError, "ground must have shape"),
    (dict(ground=np.full((16, 16), 2.0) - 2 * np.eye(16)), ValueError, "out of range [0, 1]"),
    (dict(ground=np.full((16, 16), 0.5)), ValueError, "must be 0"),
    (dict(ground=np.triu(np.full((16, 16), 0.5), 1)), ValueError, "symmetric"),
    (dict(ground="no-such-ground.tsv"), FileNotFoundError, "no-such-ground.tsv"),
])
def test_compile_errors(kw, exc, msg):
    model = mdpm.Model.read(GRID)
    with pytest.raises(exc, match=re.escape(msg)):
        mdpm.compile(model, **kw)


def test_ground_file_parse_error(tmp_path):
    g = tmp_path / "g.tsv"
    g.write_text("0 1 0.5\n0 2 zz\n")
    with pytest.raises(mdpm.ParseError) as e:
        mdpm.compile(FIG1, ground=g)
    assert e.value.file == str(g) and e.value.line == 2


def test_bad_metric_files(tmp_path):
    data = mdpm.compile(GRID).data
    flip = bytearray(data)
    flip[300] ^= 0x40
    with pytest.raises(mdpm.Error, match="checksum") as e:
        mdpm.Metric(bytes(flip))
    assert e.value.code == -11
    with pytest.raises(mdpm.Error):
        mdpm.Metric(data[:-8])
    with pytest.raises(mdpm.Error):
        mdpm.Metric(b"")
    with pytest.raises(TypeError):
        mdpm.Metric("not bytes")
    f = tmp_path / "bad.mdpm"
    f.write_bytes(bytes(flip))
    with pytest.raises(mdpm.Error, match=re.escape(str(f))):
        mdpm.load(f)
    with pytest.raises(FileNotFoundError):
        mdpm.load(tmp_path / "none.mdpm")


@pytest.mark.parametrize("call,exc,msg", [
    (lambda m: m.classify([(16, 0)], sigma=0.1), ValueError, "out of range"),
    (lambda m: m.classify([(0, 4)], sigma=0.1), ValueError, "out of range"),
    (lambda m: m.classify([(-1, 0)], sigma=0.1), ValueError, "out of range"),
    (lambda m: m.classify([("nowhere", "north")], sigma=0.1), ValueError, "unknown state"),
    (lambda m: m.classify([(0, 1, 2)]), ValueError, "(state, action) pair"),
    (lambda m: m.classify([(0.5, 1)]), TypeError, "index or a name"),
    (lambda m: m.classify([(0, 1)], sigma=-1), ValueError, "sigma must be None, > 0"),
    (lambda m: m.classify([(0, 1)], sigma="big"), ValueError, "sigma must be None, > 0"),
    (lambda m: m.classify([(0, 1)], alpha=-1.0), ValueError, "alpha"),
    (lambda m: m.classify([(0, 1)], sigma="auto", alpha=0.0), ValueError, "alpha > 0"),
    (lambda m: m.classify([], sigma=0.1, alpha=0.0), mdpm.Error, "nothing to classify"),
    (lambda m: m.query([], strategy="random", alpha=0.0), mdpm.Error, "nothing to classify"),
    (lambda m: m.classify([(0, 1)], sigma="auto", alpha=0.0), mdpm.Error, "needs alpha > 0"),
    (lambda m: m.classify([], alpha=0.0), mdpm.Error, "nothing to classify"),
    (lambda m: m.query([(0, 1)], strategy="smart"), ValueError,
     "strategy must be one of variance, random, biased, permutation, eer, runtime, got 'smart'"),
    (lambda m: m.query([(0, 1)], strategy=4), ValueError, "strategy must be one of"),
    (lambda m: m.query([(0, 1)], top=0), ValueError, "top"),
    (lambda m: m.query([(0, 1)], top=True), TypeError, "top"),
    (lambda m: m.classify(np.zeros((3, 3), dtype=int)), ValueError, "(k, 2)"),
])
def test_learning_errors(call, exc, msg):
    met = mdpm.compile(GRID)
    with pytest.raises(exc, match=re.escape(msg)):
        call(met)


def test_progress(tmp_path):
    seen = []
    met = mdpm.compile(GRID, progress=lambda i, c, b: seen.append((i, c, b)))
    assert [s[0] for s in seen] == list(range(1, met.info["iterations"] + 1))
    assert seen[-1][1] == met.info["last_change"] and seen[-1][2] == pytest.approx(met.info["bound"])
    g = met.info["gamma"]   # grid.mdp's discount: 0.95
    assert g == 0.95 and all(b == pytest.approx(g / (1 - g) * c) for _, c, b in seen)
    bounds = []
    with pytest.warns(mdpm.ConvergenceWarning):
        mdpm.compile(GRID, gamma=1.0, max_iter=3, progress=lambda i, c, b: bounds.append(b))
    assert bounds == [None, None, None]   # gamma = 1: no bound

    class Stop(Exception):
        pass

    def stop(i, c, b):
        if i == 3:
            raise Stop
    with pytest.raises(Stop):
        mdpm.compile(GRID, progress=stop)


def test_convergence_warning():
    with pytest.warns(mdpm.ConvergenceWarning, match="max_iter=2"):
        met = mdpm.compile(GRID, max_iter=2)
    assert not met.info["converged"] and met.info["iterations"] == 2
    with pytest.warns(mdpm.ConvergenceWarning, match="no iteration"):
        mdpm.compile(GRID, max_iter=0)


# -------------------------------------------- interrupt, GIL, memory

# about 3.5 s of CPU for a whole compile, 0.5 s for its first iteration
SLOW = "gen random --states 50 --actions 10 --seed 3"


@pytest.fixture(scope="module")
def slow_model(tmp_path_factory):
    p = tmp_path_factory.mktemp("slow") / "slow.mdp"
    cli(*SLOW.split(), "-o", p)
    return str(p)


def test_ctrl_c_interrupts_compile(slow_model):
    script = textwrap.dedent(f"""
        import os, signal, threading, time, mdpm
        m = mdpm.Model.read({slow_model!r})
        t0 = time.perf_counter()
        threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT)).start()
        try:
            mdpm.compile(m, threads=1)
            print("finished", time.perf_counter() - t0)
        except KeyboardInterrupt:
            print("interrupted", time.perf_counter() - t0)
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       env=dict(os.environ), timeout=120)
    word, secs = r.stdout.split()
    assert word == "interrupted", r.stdout + r.stderr
    # 0.5 s to the signal, then one report interval (0.1 s) and the unwinding;
    # a compile that ignored the signal would take its whole 3.5 s
    assert float(secs) < 2.0


def test_gil_released(slow_model):
    model = mdpm.Model.read(slow_model)
    done = threading.Event()
    out = {}

    def work():
        t = time.perf_counter()
        mdpm.compile(model, threads=1, max_iter=1)
        out["t"] = time.perf_counter() - t
        done.set()

    ticks = 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mdpm.ConvergenceWarning)
        th = threading.Thread(target=work)
        th.start()
        t0 = time.perf_counter()
        while not done.is_set():
            ticks += 1
            time.sleep(0.001)
        th.join()
    # with the GIL held for the whole compile the loop could not run while
    # it does (a few ticks before and after: 16 in 6.5 s, measured); released,
    # it ticks every 1-10 ms
    assert out["t"] > 0.2 and ticks >= max(50, out["t"] / 0.02), (out, ticks)


def rss_kb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024


def heap_bytes():
    """Bytes malloc holds for the program (glibc's mallinfo2): catches leaks
    far below a page, which RSS hides while freed heap is reused."""
    import ctypes

    class MallInfo2(ctypes.Structure):
        _fields_ = [(k, ctypes.c_size_t) for k in (
            "arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks",
            "uordblks", "fordblks", "keepcost")]
    libc = ctypes.CDLL(None)
    if not hasattr(libc, "mallinfo2"):
        return None
    libc.mallinfo2.restype = MallInfo2
    mi = libc.mallinfo2()
    return mi.uordblks + mi.hblkhd


@pytest.mark.skipif(os.environ.get("MDPM_PY_ASAN") == "1",
                    reason="ASan's quarantine keeps freed memory: RSS and mallinfo say nothing "
                           "there; the uninstrumented build runs this check")
def test_memory_flat():
    model = mdpm.Model.read(GRID)
    demo = DEMO

    def once():
        met = mdpm.compile(model, threads=1)
        met.pairs, met.states
        met.classify(demo)
        mdpm.Metric(met.data)
        try:
            mdpm.compile(model, gamma=2.0)
        except ValueError:
            pass

    for _ in range(20):
        once()
    gc.collect()
    before, heap = rss_kb(), heap_bytes()
    for _ in range(200):
        once()
    gc.collect()
    grown = rss_kb() - before
    heap = heap_bytes() - heap if heap is not None else 0
    # one leaked compile (~240 KB) per loop would be 48 MB; one leaked
    # context (820 bytes) or metric file (9 KB) per loop 160 KB or 1.8 MB
    assert grown < 1024, f"RSS grew by {grown} KB over 200 compiles"
    assert heap < 64 * 1024, f"malloc holds {heap} more bytes after 200 compiles"


def test_core_objects_cannot_crash():
    from mdpm import _mdpm
    bare = _mdpm.MetricFile.__new__(_mdpm.MetricFile)
    for call in (bare.states, bare.pairs, bare.header, bare.names, lambda: bare.data,
                 lambda: bare.classify(np.zeros((0, 2), dtype=np.int64), 1.0, 1e-3)):
        with pytest.raises(ValueError, match="no file"):
            call()
    with pytest.raises(TypeError):
        _mdpm.Model()
    with pytest.raises(ValueError, match="buffer sizes"):
        _mdpm.model_new(2, 1, b"\0" * 8, None, None, None)


def test_goal_member_as_cli(tmp_path):
    """The goal member (format 1.3): Python's classify and policy are the
    CLI's when the demonstration's leave-one-out picks it, and the file
    says it has a table."""
    met = mdpm.compile(GRID)
    assert met.learner["goals"] is True
    assert mdpm.compile(GRID, learner="paper").learner is None
    f, d = tmp_path / "g.mdpm", tmp_path / "g.demo"
    met.save(f)
    used = 0
    for demo in (DEMO, [(0, 1), (5, 1)], [(0, 2), (3, 1), (9, 1)]):
        write_demo(d, demo)
        r = cli("classify", f, d)
        used += "learner = goals" in r.stderr
        rows = [ln.split("\t") for ln in r.stdout.splitlines()[1:]]
        want = np.array([[float(v) for v in row[2:]] for row in rows])
        assert np.allclose(met.classify(demo), want, rtol=1e-9, atol=0)
        assert np.array_equal(met.policy(demo), cli_policy(f, d))
    assert used >= 1  # at least one of these demonstrations is served by the goal member


def test_goal_member_query(tmp_path):
    """The default query with the goal member: the states whose answer is
    least certain, recomputed here from classify's posterior and D."""
    met = mdpm.compile(GRID)
    f, d = tmp_path / "g.mdpm", tmp_path / "g.demo"
    met.save(f)
    write_demo(d, DEMO)
    assert "learner = goals" in cli("classify", f, d).stderr
    pi, D = met.classify(DEMO), met.pairs
    n, m = pi.shape
    err = np.empty(n)
    for x in range(n):
        err[x] = 1 - max(sum(pi[x, b] for b in range(m) if b == a or D[x, a, x, b] == 0) for a in range(m))
    err = np.maximum(err, 0)
    shown = {s for s, _ in DEMO}
    order = sorted(range(n), key=lambda x: (x in shown, -err[x], x))
    got = met.query(DEMO, top=6, scores=True)
    # the six returned are the six least certain undemonstrated states (in
    # that order, up to rounding between near-equal scores)
    rest = [err[x] for x in range(n) if x not in shown and x not in {y for y, _ in got}]
    assert min(e for _, e in got) >= max(rest, default=0) - 1e-12
    assert all(got[i][1] >= got[i + 1][1] - 1e-12 for i in range(len(got) - 1))
    assert len(got) == 6 and order[0] == got[0][0] or abs(err[order[0]] - got[0][1]) < 1e-12
    assert np.allclose([e for _, e in got], [err[x] for x, _ in got], atol=1e-12)
    assert all(e >= 0 for _, e in got) and got[0][0] not in shown
    r = cli("query", f, d, "--top", 6)
    assert "goal member's least certain states" in r.stderr
    rows = [ln.split("\t") for ln in r.stdout.splitlines()]
    assert [int(a) for a, _ in rows] == [x for x, _ in got]
    assert np.allclose([float(b) for _, b in rows], [e for _, e in got], rtol=1e-8)
    # a strategy asked for by name scores the kernel
    assert "learner = goals" not in cli("query", f, d, "--strategy", "variance").stderr
