# SPDX-License-Identifier: MIT
"""mdpm from Python: lax-bisimulation metrics of MDPs, numpy in, numpy out.

The package is a thin layer over the mdpm C library (docs/python.md): the
metric is computed by the same compiler as ``mdpm compile`` (same answers,
bit for bit, for the same model and options), with the GIL released while
it runs.

    >>> import mdpm
    >>> model = mdpm.Model.read("examples/grid.mdp")      # or mdpm.Model(P, R)
    >>> met = mdpm.compile(model, gamma=0.9)
    >>> met.states.shape, met.pairs.shape                 # d* and D
    ((16, 16), (16, 4, 16, 4))
    >>> pi = met.classify([(0, 1), (5, 3)])               # Eqs. (5)-(6), (n, m)

Errors are exceptions: :class:`ParseError` (file, line, column) for
malformed text, :class:`Error` (a ``ValueError``) for everything else the
library refuses, ``OSError`` for I/O, ``KeyboardInterrupt`` on Ctrl-C.
"""

from __future__ import annotations

import math
import os
import warnings
from typing import Any, Callable, NamedTuple, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

from . import _mdpm
from ._mdpm import ConvergenceWarning, Error, ParseError

#: argument types (PEP 484 aliases)
PathLike = Union[str, bytes, "os.PathLike[str]"]
ModelLike = Union["Model", PathLike]
Demo = Union[npt.ArrayLike, Sequence[tuple[Union[int, str], Union[int, str]]]]
Sigma = Union[None, float, str]

__version__ = _mdpm.version
__all__ = ["Model", "Metric", "compile_metric", "load", "solve", "Solution", "ground_distance", "gen",
           "demo", "read_demo", "parse_demo", "score", "MetricClassifier", "Error", "ParseError", "ConvergenceWarning",
           "PROB_TOL", "SIGMA_GRID", "STRATEGIES", "QUERY_DEFAULT", "STORES", "REWARDS"]

#: |row sum - 1| a model may have (the CLI's ``--prob-tol`` default); rows
#: are renormalized to sum to 1 after the check.
PROB_TOL = 1e-5

#: The bandwidths ``sigma="auto"`` chooses from (the library's grid).
SIGMA_GRID = (1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0)

#: The query strategies the library knows, by name (``mdpm query --strategy``).
STRATEGIES = tuple(_mdpm.strategies())

#: The strategy :meth:`Metric.query` uses without one (``mdpm query``'s default).
QUERY_DEFAULT = STRATEGIES[_mdpm.QUERY_DEFAULT]

#: What a metric file stores (``mdpm compile --store``).
STORES = ("pairs", "states")
_STORE_CODES = {"pairs": _mdpm.STORE_PAIRS, "states": _mdpm.STORE_STATES}

_PRECISIONS = {"f32": _mdpm.PREC_F32, "u16": _mdpm.PREC_U16, "u8": _mdpm.PREC_U8}
_PRECISION_NAMES = {v: k for k, v in _PRECISIONS.items()}
_GROUNDS = {"hops": _mdpm.GROUND_HOPS, "zero-one": _mdpm.GROUND_ZERO_ONE}
_GROUND_NAMES = {_mdpm.GROUND_HOPS: "hops", _mdpm.GROUND_ZERO_ONE: "zero-one",
                 _mdpm.GROUND_FILE: "file"}
_SOLVERS = {"auto": _mdpm.SOLVER_AUTO, "fast": _mdpm.SOLVER_FAST,
            "reference": _mdpm.SOLVER_REFERENCE, "pi": _mdpm.SOLVER_PI}
_DTYPES = {_mdpm.PREC_F32: np.dtype("<f4"), _mdpm.PREC_U16: np.dtype("<u2"),
           _mdpm.PREC_U8: np.dtype("u1")}


def _real(x, what):
    """A float from a Python or numpy number (bool refused)."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise TypeError(f"{what} must be a number, not {type(x).__name__}")
    return float(x)


def _count(x, what, lo=0, hi=2**32 - 1):
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, np.integer)):
        raise TypeError(f"{what} must be an integer, not {type(x).__name__}")
    if not lo <= x <= hi:
        raise ValueError(f"{what} must be from {lo} to {hi}, got {x}")
    return int(x)


def _floats(a, what):
    """A C-contiguous float64 copy-if-needed of an array-like of numbers."""
    arr = np.asarray(a)
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"{what} must hold real numbers, got dtype {arr.dtype}")
    return np.ascontiguousarray(arr, dtype=np.float64)


def _readonly(buf, shape, dtype=np.float64):
    """A read-only array over an immutable bytes object (no copy)."""
    return np.frombuffer(buf, dtype=dtype).reshape(shape)


# ---------------------------------------------------------------- Model

def _finite_rewards(R, full):
    """full as contiguous doubles, once every entry of R is finite (the
    first that is not named by its index)."""
    bad = np.argwhere(~np.isfinite(R))
    if bad.size:
        where = ", ".join(str(int(i)) for i in bad[0])
        raise ValueError(f"R[{where}] = {R[tuple(bad[0])]} is not finite")
    return np.ascontiguousarray(full, dtype=np.float64)


def _names_are_sequences(states, actions):
    for names, what in ((states, "states"), (actions, "actions")):
        if isinstance(names, (str, bytes)):
            raise TypeError(f"{what} must be a sequence of names, not a single string")


class Model:
    """A finite MDP: n states, m actions, P(s, a, t) and rewards.

    ``Model(P, R=None, states=None, actions=None, discount=None)`` builds one
    from arrays (copied):

    * ``P``: shape (n, m, n), ``P[s, a, t]`` = probability of t after a in s.
      Entries must be finite and in [0, 1], every row ``P[s, a, :]`` must sum
      to 1 within :data:`PROB_TOL` (the Cassandra reader's rule); rows are
      then renormalized to sum to 1 exactly as the reader does.
    * ``R``: None (no rewards), shape (n, m) (``R[s, a]``), (n,) (a reward
      per state, the same for every action) or (n, m, n) (``R[s, a, t]`` per
      transition).  Finite.
    * ``states`` / ``actions``: optional names (printable UTF-8, distinct).
    * ``discount``: the discount a written file carries, or None.

    ``Model.read(path)`` and ``Model.parse(text)`` read Cassandra's format
    (formats/cassandra-mdp.md).  Arrays are read-only numpy views.
    """

    def __init__(self, P: Any, R: Optional[npt.ArrayLike] = None, states: Optional[Sequence[str]] = None,
                 actions: Optional[Sequence[str]] = None, discount: Optional[float] = None) -> None:
        if _is_sparse(P) or (isinstance(P, (list, tuple)) and P and all(map(_is_sparse, P))):
            self._m = Model._sparse_core(P, R, None, states, actions)
            if discount is not None:
                self._m.set_discount(_real(discount, "discount"))
            self._load()
            return
        P = _floats(P, "P")
        if P.ndim != 3 or P.shape[0] != P.shape[2] or P.shape[0] == 0 or P.shape[1] == 0:
            raise ValueError(f"P must have shape (n, m, n) with n, m >= 1, got {P.shape}")
        n, m, _ = P.shape
        full = None
        if R is not None:
            R = _floats(R, "R")
            if R.shape == (n, m, n):
                full = R
            elif R.shape == (n, m):
                full = np.repeat(R[:, :, None], n, axis=2)
            elif R.shape == (n,):
                full = np.broadcast_to(R[:, None, None], (n, m, n))
            else:
                raise ValueError(f"R must have shape (n, m) = {(n, m)}, (n,) = {(n,)} or "
                                 f"(n, m, n) = {(n, m, n)}, got {R.shape}")
            full = _finite_rewards(R, full)
        _names_are_sequences(states, actions)
        self._m = _mdpm.model_new(n, m, P, full, states, actions)
        if discount is not None:
            self._m.set_discount(_real(discount, "discount"))
        self._load()

    @classmethod
    def _wrap(cls, core):
        self = cls.__new__(cls)
        self._m = core
        self._load()
        return self

    def _load(self):
        info = self._m.info()
        n, m = info["n_states"], info["n_actions"]
        self.n_states, self.n_actions = n, m
        P, R, r, start = self._m.arrays()
        #: transition probabilities, (n, m, n), read-only
        self.P = _readonly(P, (n, m, n))
        #: reward of each transition R[s, a, t], (n, m, n) (costs negated)
        self.R = _readonly(R, (n, m, n))
        #: expected reward r[s, a] = sum_t P[s, a, t] R[s, a, t], (n, m)
        self.r = _readonly(r, (n, m))
        #: the file's start distribution, (n,), or None
        self.start = None if start is None else _readonly(start, (n,))
        self.states, self.actions = self._m.names()
        #: the file's `discount:` value, or None when it had none
        self.discount = info["discount"] if info["has_discount"] else None
        #: True when the file said "values: cost" (R is then the negated cost)
        self.values_cost = info["values_cost"]
        #: FNV-1a 64 of the source text (or of P and R for array models);
        #: stored in metric files as the model hash
        self.source_hash = info["source_hash"]

    @classmethod
    def read(cls, path: PathLike, prob_tol: float = PROB_TOL, ignore_observations: bool = False) -> Model:
        """Read a model file in Cassandra's format (formats/cassandra-mdp.md).

        ``prob_tol``: allowed |row sum - 1| (``--prob-tol``).
        ``ignore_observations``: accept a POMDP and use its underlying MDP
        (the library's ``mdpm_parse_opts.ignore_observations``).
        Raises :class:`ParseError` (with file, line, column) for malformed
        text and ``OSError`` when the file cannot be read.
        """
        return cls._wrap(_mdpm.model_read(os.fspath(path), _real(prob_tol, "prob_tol"),
                                          bool(ignore_observations)))

    @classmethod
    def parse(cls, text: Union[str, bytes], filename: str = "<string>", prob_tol: float = PROB_TOL,
              ignore_observations: bool = False) -> Model:
        """Parse Cassandra-format text (str or bytes); ``filename`` is used
        in error messages only.  Otherwise as :meth:`read`."""
        if isinstance(text, str):
            text = text.encode("utf-8")
        return cls._wrap(_mdpm.model_parse(bytes(text), str(filename),
                                           _real(prob_tol, "prob_tol"), bool(ignore_observations)))

    @property
    def shape(self) -> tuple[int, int]:
        """(n_states, n_actions)"""
        return (self.n_states, self.n_actions)

    def to_string(self) -> str:
        """The model in Cassandra format (values with 17 significant digits,
        so that they read back exactly)."""
        return self._m.write().decode("utf-8")

    def write(self, path: PathLike) -> None:
        """Write the model in Cassandra format to ``path``, atomically."""
        _mdpm.write_atomic(os.fspath(path), self._m.write())

    def __repr__(self):
        return f"<mdpm.Model: {self.n_states} states, {self.n_actions} actions>"

    # ------------------------------------------------ sparse input (issue 25)

    @classmethod
    def from_sparse(cls, P: Any, R: Any = None, shape: Optional[tuple[int, int]] = None,
                    states: Optional[Sequence[str]] = None, actions: Optional[Sequence[str]] = None,
                    discount: Optional[float] = None) -> Model:
        """A model from sparse transitions, without a dense (n, m, n) array.

        ``P`` is one of

        * a ``scipy.sparse`` matrix of shape (n*m, n): row ``s*m + a`` is
          P(s, a, .), the layout of ``P.reshape(n*m, n)`` for a dense P
          (``n_actions`` is then rows / columns);
        * a sequence of m ``scipy.sparse`` (n, n) matrices, ``P[a][s, t]``
          (the per-action layout of pymdptoolbox);
        * a triple ``(rows, cols, probs)`` of equal-length arrays, rows
          ``s*m + a`` and cols ``t`` (scipy's COO form), with
          ``shape=(n, m)``; or a 4-tuple ``(rows, cols, probs, rewards)``
          with a reward per entry.

        Duplicate entries are summed (as scipy does).  ``R``: None, (n, m),
        (n,), or (sparse input only) a sparse matrix in P's layout giving
        R[s, a, t] at P's entries.  Per-entry rewards of duplicates become
        their probability-weighted mean, so ``r[s, a]`` is the expected
        reward.  Rows must sum to 1 within :data:`PROB_TOL`, as for
        :class:`Model`.

        Only the caller's side is sparse: the C model (and the metric
        compiler) stores P and R densely, n*m*n doubles each (a sparse C
        model is issue 28's), so memory is bounded by that, not by the
        number of entries.
        """
        self = cls.__new__(cls)
        self._m = cls._sparse_core(P, R, shape, states, actions)
        if discount is not None:
            self._m.set_discount(_real(discount, "discount"))
        self._load()
        return self

    @staticmethod
    def _sparse_core(P, R, shape, states, actions):
        rewards = None
        if _is_sparse(P) or isinstance(P, (list, tuple)) and P and all(map(_is_sparse, P)):
            if _is_sparse(P):
                n_rows, n = P.shape
                if n == 0 or n_rows % n or n_rows == 0:
                    raise ValueError(f"a sparse P has shape (n*m, n), got {P.shape}")
                m = n_rows // n
                c = P.tocoo()
                rows, cols, probs = c.row, c.col, c.data
            else:
                m = len(P)
                n = P[0].shape[0]
                parts = []
                for a, Pa in enumerate(P):
                    if Pa.shape != (n, n):
                        raise ValueError(f"P[{a}] has shape {Pa.shape}; every action's matrix is "
                                         f"(n, n) = {(n, n)}")
                    c = Pa.tocoo()
                    parts.append((c.row.astype(np.int64) * m + a, c.col, c.data))
                rows = np.concatenate([q[0] for q in parts])
                cols = np.concatenate([q[1] for q in parts])
                probs = np.concatenate([q[2] for q in parts])
            if shape is not None and tuple(shape) != (n, m):
                raise ValueError(f"shape={tuple(shape)} but P's shape gives (n, m) = {(n, m)}")
            if _is_sparse(R) or isinstance(R, (list, tuple)) and R and all(map(_is_sparse, R)):
                Rm = R if _is_sparse(R) else None
                if Rm is None:  # per action: stack to P's (n*m, n) rows
                    if len(R) != m:
                        raise ValueError(f"R has {len(R)} matrices for {m} actions")
                    rr = [Ra.tocsr() for Ra in R]
                    rewards = np.array([rr[int(r) % m][int(r) // m, int(t)] for r, t in zip(rows, cols)],
                                       dtype=np.float64)
                else:
                    if Rm.shape != (n * m, n):
                        raise ValueError(f"a sparse R has P's shape {(n * m, n)}, got {Rm.shape}")
                    rewards = np.asarray(Rm.tocsr()[rows, cols], dtype=np.float64).ravel()
                R = None
        else:
            if not isinstance(P, tuple) or len(P) not in (3, 4):
                raise TypeError("P must be a scipy.sparse matrix, a sequence of them, or a tuple "
                                "(rows, cols, probs[, rewards])")
            if shape is None:
                raise ValueError("the (rows, cols, probs) form needs shape=(n_states, n_actions)")
            n = _count(shape[0], "shape[0]", 1)
            m = _count(shape[1], "shape[1]", 1)
            rows, cols, probs = P[0], P[1], P[2]
            if len(P) == 4:
                rewards = P[3]
        rows = np.asarray(rows)
        cols = np.asarray(cols)
        for v, what in ((rows, "rows"), (cols, "cols")):
            if v.dtype.kind not in "iu":
                raise TypeError(f"{what} must hold integers, got dtype {v.dtype}")
        rows = np.ascontiguousarray(rows, dtype=np.int64).ravel()
        cols = np.ascontiguousarray(cols, dtype=np.int64).ravel()
        probs = _floats(probs, "probs").ravel()
        if not (rows.size == cols.size == probs.size):
            raise ValueError(f"rows, cols and probs differ in length ({rows.size}, {cols.size}, "
                             f"{probs.size})")
        for v, hi, what in ((rows, n * m, "rows"), (cols, n, "cols")):
            bad = np.flatnonzero((v < 0) | (v >= hi))
            if bad.size:
                i = int(bad[0])
                raise ValueError(f"{what}[{i}] = {v[i]} is out of range 0..{hi - 1}")
        bad = np.flatnonzero(~((probs >= 0) & (probs <= 1)))
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"probs[{i}] = {probs[i]} is not a probability in [0, 1]")
        if rewards is not None:
            rewards = _floats(rewards, "rewards").ravel()
            if rewards.size != probs.size:
                raise ValueError(f"rewards has {rewards.size} entries for {probs.size} transitions")
            bad = np.flatnonzero(~np.isfinite(rewards))
            if bad.size:
                i = int(bad[0])
                raise ValueError(f"rewards[{i}] = {rewards[i]} is not finite")
        full = None
        if R is not None:
            R = _floats(R, "R")
            if R.shape == (n, m):  # expanded over t in C
                full = R
            elif R.shape == (n,):
                full = np.broadcast_to(R[:, None], (n, m))
            else:
                raise ValueError(f"R must have shape (n, m) = {(n, m)} or (n,) = {(n,)} with sparse "
                                 f"P (or be sparse in P's layout), got {R.shape}")
            full = _finite_rewards(R, full)
        _names_are_sequences(states, actions)
        return _mdpm.model_new_sparse(n, m, rows, cols, probs, rewards, full, states, actions)

    @classmethod
    def from_gymnasium(cls, P: Any, discount: Optional[float] = None) -> Model:
        """A model from a Gymnasium toy-text transition dict (``env.unwrapped.P``).

        ``P[s][a]`` is a list of ``(p, s2, r, terminated)`` for states
        ``s = 0..n-1`` and actions ``a = 0..m-1`` (the same actions in every
        state); gymnasium itself is not imported.

        * Entries with the same successor are summed, and their rewards
          become the probability-weighted mean, so ``r[s, a] = sum p r``
          (the expected reward) and ``R[s, a, t]`` is the mean reward of
          reaching t.
        * Every ``terminated`` entry goes to one absorbing **sink** state
          appended at the end, index n (with its reward; the sink loops to
          itself with reward 0 under every action), so that value iteration
          gives the episodic values Gymnasium's semantics imply (no value
          after termination).  The sink is added only when some entry
          terminates: the model has n + 1 states then, else n.
          (FrozenLake's holes and goal, which Gymnasium makes terminal
          self-loops, therefore lead to the sink.)

        ``discount``: stored as the model's ``discount:`` (None: none).
        Probabilities must be in [0, 1] and sum to 1 per (s, a) within
        :data:`PROB_TOL`.
        """
        try:
            n = len(P)
        except TypeError:
            raise TypeError(f"P must be a dict (or list) of states, not {type(P).__name__}") from None
        if n == 0:
            raise ValueError("P has no states")

        def state(s):
            try:
                return P[s]
            except (KeyError, IndexError):
                raise ValueError(f"P has {n} entries but no state {s} (states are 0..{n - 1})") from None

        m = len(state(0))
        if m == 0:
            raise ValueError("P[0] has no actions")
        rows, cols, probs, rews, term = [], [], [], [], False
        for s in range(n):
            Ps = state(s)
            if len(Ps) != m:
                raise ValueError(f"P[{s}] has {len(Ps)} actions, P[0] has {m}: every state needs the same")
            for a in range(m):
                try:
                    outs = Ps[a]
                except (KeyError, IndexError):
                    raise ValueError(f"P[{s}] has no action {a} (actions are 0..{m - 1})") from None
                if len(outs) == 0:
                    raise ValueError(f"P[{s}][{a}] is empty: an action needs a successor")
                for j, e in enumerate(outs):
                    try:
                        p, t, r, done = e
                    except (TypeError, ValueError):
                        raise ValueError(f"P[{s}][{a}][{j}] = {e!r}: expected (p, next_state, reward, "
                                         "terminated)") from None
                    if isinstance(t, (bool, np.bool_)) or not isinstance(t, (int, np.integer)) \
                            or not 0 <= t < n:
                        raise ValueError(f"P[{s}][{a}][{j}]: next state {t!r} is not a state 0..{n - 1}")
                    p = _real(p, f"P[{s}][{a}][{j}] probability")
                    r = _real(r, f"P[{s}][{a}][{j}] reward")
                    if not 0 <= p <= 1:
                        raise ValueError(f"P[{s}][{a}][{j}]: probability {p} is not in [0, 1]")
                    if not math.isfinite(r):
                        raise ValueError(f"P[{s}][{a}][{j}]: reward {r} is not finite")
                    done = bool(done)
                    term |= done
                    rows.append(s * m + a)
                    cols.append(n if done else int(t))
                    probs.append(p)
                    rews.append(r)
        size = n + 1 if term else n
        rows = np.array(rows, dtype=np.int64)
        if term:  # the sink's rows follow (row s*m + a does not depend on n)
            rows = np.concatenate([rows, np.arange(n * m, n * m + m, dtype=np.int64)])
            cols = cols + [n] * m
            probs = probs + [1.0] * m
            rews = rews + [0.0] * m
        self = cls.__new__(cls)
        self._m = cls._sparse_core((rows, np.array(cols, dtype=np.int64), np.array(probs),
                                    np.array(rews)), None, (size, m), None, None)
        if discount is not None:
            self._m.set_discount(_real(discount, "discount"))
        self._load()
        return self

    # ---------------------------------------------- pickling (issue 25)

    def __reduce__(self):
        # The Cassandra text carries names, discount, start and the cost
        # flag; the tables and the hash go along exactly (re-parsing would
        # renormalize P's rows and hash the text instead).
        return (_model_restore, (self._m.write(), self.P.tobytes(), self.R.tobytes(),
                                 self.r.tobytes(), self.source_hash, self.values_cost))

    def read_demo(self, path: PathLike) -> np.ndarray:
        """A demonstration file (formats/demo.md) read against this model's
        names and counts: :func:`read_demo`."""
        return read_demo(path, self)


def _is_sparse(x):
    """A scipy.sparse matrix or array (without importing scipy)."""
    return hasattr(x, "tocoo") and hasattr(x, "nnz") and getattr(x, "ndim", 2) == 2


def _model_restore(text, P, R, r, source_hash, values_cost):
    """Unpickle a :class:`Model` (:meth:`Model.__reduce__`)."""
    core = _mdpm.model_parse(bytes(text), "<pickle>", 1e-3, False)
    core.restore(P, R, r, source_hash, values_cost)
    return Model._wrap(core)


def _model_of(model):
    if isinstance(model, Model):
        return model
    if isinstance(model, (str, bytes, os.PathLike)):
        return Model.read(model)
    raise TypeError(f"model must be an mdpm.Model or a path, not {type(model).__name__}")


def _ground_matrix(g, n):
    """Check a user ground distance with the rules of a ground file
    (formats/ground-distance.md): (n, n), in [0, 1], 0 on the diagonal,
    symmetric."""
    d = _floats(g, "ground")
    if d.shape != (n, n):
        raise ValueError(f"ground must have shape (n, n) = {(n, n)}, got {d.shape}")
    bad = np.argwhere(~((d >= 0) & (d <= 1)))
    if bad.size:
        i, j = (int(v) for v in bad[0])
        raise ValueError(f"ground[{i}, {j}] = {d[i, j]} is out of range [0, 1]")
    diag = np.flatnonzero(np.diagonal(d) != 0)
    if diag.size:
        i = int(diag[0])
        raise ValueError(f"ground[{i}, {i}] must be 0, found {d[i, i]}")
    asym = np.argwhere(d != d.T)
    if asym.size:
        i, j = (int(v) for v in asym[0])
        raise ValueError(f"ground[{i}, {j}] = {d[i, j]} but ground[{j}, {i}] = {d[j, i]}: "
                         "a ground distance is symmetric")
    return d


def ground_distance(model: ModelLike, kind: str = "hops") -> np.ndarray:
    """The ground distance d0 the compiler starts from, (n, n):
    ``"hops"`` (shortest path in the undirected support graph over its
    largest finite value; unreachable pairs 1) or ``"zero-one"``."""
    model = _model_of(model)
    if kind not in _GROUNDS:
        raise ValueError(f"kind must be 'hops' or 'zero-one', got {kind!r}")
    n = model.n_states
    return _readonly(_mdpm.ground(model._m, _GROUNDS[kind]), (n, n))


# -------------------------------------------------------------- compile

#: gamma of :func:`compile` when the model has no ``discount:`` line
COMPILE_GAMMA = 0.9


def compile(model: ModelLike, gamma: Optional[float] = None, ground_weight: Optional[float] = None,
            reward_weight: float = 0.0, ground: Any = "hops", tol: float = 1e-6, precision: str = "f32",
            threads: Optional[int] = None, max_iter: int = 1000,
            progress: Optional[Callable[[int, float, Optional[float]], object]] = None,
            solver: str = "auto", names: bool = True, store: str = "pairs",
            learner: str = "auto") -> Metric:
    """Compute the lax-bisimulation metric of ``model`` (docs/metric.md).

    The same computation as ``mdpm compile`` with the same options::

        delta_d((x,a),(y,b)) = c_r |r(x,a) - r(y,b)| + c_g d0(x,y) + gamma K_d(P(x,a), P(y,b))
        d_{k+1}(x,y) = Hausdorff_{delta_{d_k}}({x} x A, {y} x A),  d_0 = ground

    * ``model``: a :class:`Model` (or a path, read with :meth:`Model.read`).
    * ``gamma`` in [0, 1]; None: the model's ``discount:`` when it has one,
      else 0.9 (as ``mdpm compile`` without ``--gamma``);
      ``ground_weight`` c_g (None: 1 - gamma);
      ``reward_weight`` c_r; c_g + c_r <= 1.
    * ``ground``: ``"hops"``, ``"zero-one"``, an (n, n) array (in [0, 1],
      symmetric, 0 on the diagonal) or the path of a ground-distance file.
    * ``tol``: |d - d*| bound to reach (gamma < 1); ``max_iter`` iterations
      at most (0: D from the ground distance, no iteration); a
      :class:`ConvergenceWarning` when it stops there.
    * ``precision``: storage of the metric file, ``"f32"``, ``"u16"`` or ``"u8"``.
    * ``threads``: worker threads; None for ``MDPM_THREADS`` when set (1..256,
      else ValueError) or one per CPU the process may use (affinity, cgroup
      quota); the result is bit-identical for every count.
    * ``solver``: ``"auto"`` (``mdpm compile``'s default: ``"pi"`` for a
      Markov chain where it wins clearly -- one action, rows of at most 16
      states, at least half of the state pairs with a transport LP, and
      value iteration needing 100 or more iterations -- else ``"fast"``;
      docs/performance.md, "The default solver"), ``"fast"``,
      ``"reference"`` or ``"pi"`` (policy iteration); ``info["solver"]``
      says which ran.
    * ``progress``: None or ``f(iteration, change, bound)`` called after each
      iteration (bound None when gamma = 1); an exception it raises stops
      the compile and propagates.
    * ``names``: store the model's names in the file.
    * ``store``: ``"pairs"`` (d* and D over every pair of pairs) or
      ``"states"`` (d*, d0, rewards and the transition rows; D is derived
      on demand, within the bound ``info["d_error"]`` of the compiled D --
      ``mdpm compile --store states``, formats/mdpm-metric.md).
    * ``learner``: ``"auto"`` stores the default learner the compiler
      chooses by simulating goal tasks on the model (``mdpm compile``'s
      default; docs/runtime.md, "The default learner"), ``"paper"`` none
      (the format 1.0/1.1 file; :meth:`Metric.classify` then uses the
      paper's rule).

    The GIL is released while the compiler runs; Ctrl-C raises
    ``KeyboardInterrupt`` within about 0.1 s and frees everything.
    Returns a :class:`Metric`.
    """
    model = _model_of(model)
    if gamma is None:
        gamma = model.discount if model.discount is not None else COMPILE_GAMMA
    g = _real(gamma, "gamma")
    cg = math.nan if ground_weight is None else _real(ground_weight, "ground_weight")
    cr = _real(reward_weight, "reward_weight")
    t = _real(tol, "tol")
    it = _count(max_iter, "max_iter")
    th = 0 if threads is None else _count(threads, "threads", 1, 256)
    if precision not in _PRECISIONS:
        raise ValueError(f"precision must be f32, u16 or u8, got {precision!r}")
    if store not in _STORE_CODES:
        raise ValueError(f"store must be pairs or states, got {store!r}")
    if solver not in _SOLVERS:
        raise ValueError(f"solver must be auto, fast, reference or pi, got {solver!r}")
    if progress is not None and not callable(progress):
        raise TypeError("progress must be callable or None")
    if learner not in ("auto", "paper"):
        raise ValueError(f"learner must be auto or paper, got {learner!r}")
    gm = gpath = None
    if isinstance(ground, str) and ground in _GROUNDS:
        kind = _GROUNDS[ground]
    elif isinstance(ground, (str, bytes, os.PathLike)):
        kind, gpath = _mdpm.GROUND_FILE, os.fspath(ground)
    else:
        kind, gm = _mdpm.GROUND_FILE, _ground_matrix(ground, model.n_states)
    data, stats = _mdpm.compile(model._m, g, cg, cr, t, it, kind, gm, gpath, _SOLVERS[solver], th,
                                _PRECISIONS[precision], _STORE_CODES[store], bool(names), progress,
                                learner == "auto")
    # the compile tells pi from value iteration; the request tells the rest
    pi = stats.pop("policy_iteration")
    stats["solver"] = "pi" if pi else "reference" if solver == "reference" else "fast"
    met = Metric(data, stats=stats)
    if stats["iterations"] == 0:
        warnings.warn("max_iter=0: no iteration; D = delta_{d0} and no bound on |d - d*|",
                      ConvergenceWarning, stacklevel=2)
    elif not stats["converged"]:
        warnings.warn(f"max_iter={stats['iterations']} reached before the tolerance; last change "
                      f"{stats['last_change']:.3g}", ConvergenceWarning, stacklevel=2)
    return met


# --------------------------------------------------------------- Metric

class Metric:
    """A compiled metric: the bytes of a metric file (formats/mdpm-metric.md).

    ``Metric(data)`` validates a file image (``bytes``) exactly as the
    runtime does; :func:`load` reads one from disk and :func:`compile`
    makes one.  Everything below reads from those bytes, so a compiled
    metric and the same metric saved and loaded again give equal arrays.

    * :attr:`states` (n, n) and :attr:`pairs` (n, m, n, m): d* and D as
      float64, decoded once on first use, read-only (``.copy()`` to modify).
    * :attr:`state_values` / :attr:`pair_values`: the stored strict upper
      triangles as they are in the file (float32 for f32, the integers
      q with distance q * scale for u16/u8) -- read-only numpy *views of the
      file's bytes*, no copy.  A full square matrix cannot be a view of a
      triangle, so :attr:`states` / :attr:`pairs` are decoded copies.
    * :attr:`info`: the header (and the compile's statistics).

    Either store opens (``info["store"]``): a states-store file is opened
    with the runtime's ``mdpm_rt_open_states`` and a solver workspace the
    Metric owns, and D is derived from it on demand (by :attr:`pairs`,
    :meth:`classify`, :meth:`query`).  Uses of one states-store Metric from
    several threads take turns (the solver writes its workspace).
    """

    def __init__(self, data: Union[bytes, bytearray, memoryview], stats: Optional[dict] = None,
                 name: str = "") -> None:
        if isinstance(data, (bytearray, memoryview)):
            data = bytes(data)
        if not isinstance(data, bytes):
            raise TypeError(f"data must be bytes, not {type(data).__name__}")
        self._f = _mdpm.MetricFile(data, str(name))
        self._h = self._f.header()
        self._stats = dict(stats) if stats else None
        self.n_states, self.n_actions = self._h["n_states"], self._h["n_actions"]
        self.state_names, self.action_names = self._f.names()
        self._states = self._pairs = None
        self._name = str(name)

    @classmethod
    def load(cls, path: PathLike) -> Metric:
        """Read and validate a metric file.  ``mdpm.Error`` (with the
        runtime's reason: checksum, truncation, ...) when it is not valid."""
        p = os.fspath(path)
        with open(p, "rb") as f:
            data = f.read()
        return cls(data, name=p)

    @property
    def data(self):
        """The file's bytes."""
        return self._f.data

    def to_bytes(self):
        """The file's bytes (the same object as :attr:`data`)."""
        return self._f.data

    def save(self, path: PathLike) -> None:
        """Write the metric file to ``path`` atomically (temporary file,
        fsync, rename: an error never leaves a partial file)."""
        _mdpm.write_atomic(os.fspath(path), self._f.data)

    @property
    def shape(self):
        """(n_states, n_actions)"""
        return (self.n_states, self.n_actions)

    @property
    def states(self):
        """d*(x, y), (n, n) float64, read-only; decoded once."""
        if self._states is None:
            n = self.n_states
            self._states = _readonly(self._f.states(), (n, n))
        return self._states

    @property
    def pairs(self):
        """D((x, a), (y, b)) as ``pairs[x, a, y, b]``, (n, m, n, m) float64,
        read-only; decoded once.  From a states store every entry is derived
        by the runtime's solver (``mdpm dump --pairs`` of that file): within
        ``info["d_error"]`` of the compiled D, at the cost of one transport
        problem per entry."""
        if self._pairs is None:
            n, m = self.n_states, self.n_actions
            self._pairs = _readonly(self._f.pairs(), (n, m, n, m))
        return self._pairs

    def _section(self, key, count):
        off = self._h[key]
        if off < 0:
            return None
        dt = _DTYPES[self._h["precision"]]
        return np.frombuffer(self._f.data, dtype=dt, count=count, offset=off)

    @property
    def state_values(self):
        """The stored d* triangle (row-major strict upper triangle,
        n(n-1)/2 values in the file's type): a read-only view of the file."""
        n = self.n_states
        return self._section("state_values_offset", n * (n - 1) // 2)

    @property
    def pair_values(self):
        """The stored D triangle (N(N-1)/2 values, N = n m), pairs indexed
        x * m + a: a read-only view of the file, or None when the file
        does not store D (a states store)."""
        N = self.n_states * self.n_actions
        return self._section("pair_values_offset", N * (N - 1) // 2)

    @property
    def info(self):
        """A dict: n_states, n_actions, precision, ground, gamma,
        ground_weight, reward_weight, tol, iterations, last_change, bound
        (None when not valid), converged, model_hash, bytes, state_scale,
        pair_scale, store (``"pairs"`` or ``"states"``), policy_iteration
        and solver (``"pi"``, or ``"fast-or-reference"``: the file does not
        tell those two apart; after :func:`compile` the one that ran,
        ``"pi"``, ``"fast"`` or ``"reference"``); for a states store also
        max_support (K), successors, workspace_bytes (the solver's,
        ``MDPM_RT_STATES_WORKSPACE(K)``), prob_tv (largest total variation
        of an encoded row from the model's) and d_error (|D derived - D
        compiled| <= d_error), as ``mdpm inspect --json``; after
        :func:`compile` also the compiler's statistics (lps_solved,
        lps_skipped, lps_warm, lps_bounded, pairs_anchored, memory_peak)."""
        h = self._h
        bv = bool(h["flags"] & _mdpm.FLAG_BOUND_VALID)
        out = {
            "n_states": h["n_states"], "n_actions": h["n_actions"],
            "precision": _PRECISION_NAMES.get(h["precision"], h["precision"]),
            "ground": _GROUND_NAMES.get(h["ground_kind"], h["ground_kind"]),
            "gamma": h["gamma"], "ground_weight": h["ground_weight"],
            "reward_weight": h["reward_weight"], "tol": h["tol"],
            "iterations": h["iterations"], "last_change": h["last_change"],
            "bound": h["bound"] if bv else None,
            "converged": bool(h["flags"] & _mdpm.FLAG_CONVERGED),
            "model_hash": h["model_hash"], "bytes": h["bytes"],
            "state_scale": h["state_scale"], "pair_scale": h["pair_scale"],
            "store": "pairs" if h["states_store"] is None else "states",
            "policy_iteration": bool(h["flags"] & _mdpm.FLAG_POLICY_ITERATION),
        }
        out["solver"] = "pi" if out["policy_iteration"] else "fast-or-reference"
        if self._stats and "solver" in self._stats:
            out["solver"] = self._stats["solver"]
        if h["states_store"] is not None:
            out.update(h["states_store"])
        if self._stats:
            for k in ("lps_solved", "lps_skipped", "lps_warm", "lps_bounded", "pairs_anchored",
                      "memory_peak"):
                out[k] = self._stats[k]
        return out

    # ---------------------------------------------------------- learning

    def _demo(self, demo):
        """(k, 2) int64 (state, action) rows from pairs of indices or names."""
        rows = list(demo) if not isinstance(demo, np.ndarray) else demo
        if isinstance(rows, np.ndarray) and rows.dtype.kind in "iu":
            arr = rows
        else:
            if len(rows) == 0:
                return np.zeros((0, 2), dtype=np.int64)
            snames = {s: i for i, s in enumerate(self.state_names or ())}
            anames = {a: i for i, a in enumerate(self.action_names or ())}
            out = []
            for k, row in enumerate(rows):
                try:
                    s, a = row
                except (TypeError, ValueError):
                    raise ValueError(f"demonstration entry {k}: expected a (state, action) pair, "
                                     f"got {row!r}") from None
                out.append((self._index(s, snames, "state", k), self._index(a, anames, "action", k)))
            arr = np.array(out, dtype=np.int64)
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise ValueError(f"a demonstration is (k, 2) (state, action) rows, got shape {arr.shape}")
        return np.ascontiguousarray(arr, dtype=np.int64)

    @staticmethod
    def _index(v, names, what, k):
        if isinstance(v, str):
            if v not in names:
                raise ValueError(f"demonstration entry {k}: unknown {what} {v!r}")
            return names[v]
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
            raise TypeError(f"demonstration entry {k}: the {what} must be an index or a name, "
                            f"not {type(v).__name__}")
        return int(v)

    @staticmethod
    def _sigma(sigma):
        if sigma is None:
            return -1.0  # the file's learner (the paper's rule, auto, without one)
        if isinstance(sigma, str):
            if sigma != "auto":
                raise ValueError(f"sigma must be None, > 0 or 'auto', got {sigma!r}")
            return 0.0
        s = _real(sigma, "sigma")
        if not (s > 0 and math.isfinite(s)):
            raise ValueError(f"sigma must be None, > 0 or 'auto', got {sigma!r}")
        return s

    @staticmethod
    def _alpha(alpha):
        if alpha is None:
            return -1.0  # the learner's own
        a = _real(alpha, "alpha")
        if not (a >= 0 and math.isfinite(a)):
            raise ValueError(f"alpha must be a finite number >= 0, got {alpha!r}")
        return a

    @property
    def learner(self):
        """The file's default learner for a demonstration of each size, as
        ``mdpm inspect`` shows it, or None (a file compiled with
        ``learner="paper"`` or by a format 1.0/1.1 writer).  ``"goals"`` is
        True when the file has a goal table (format 1.3, models of up to
        1024 states): ``classify`` and ``policy`` then let the
        demonstration's leave-one-out choose between the goal member and the
        kernel (docs/runtime.md, "The goal member")."""
        return self._f.learner()

    def classify(self, demo: Demo, sigma: Sigma = None, alpha: Optional[float] = None) -> np.ndarray:
        """Generalize a demonstration to every state, as ``mdpm classify``.

        ``sigma=None`` (the default): the file's default learner
        (docs/runtime.md, "The default learner": the pairs kernel
        exp(-D/sigma) or the hops kernel [a = b] exp(-h/sigma), with the
        label-frequency prior, and the bandwidth the compiler chose for this
        many demonstrated states); a file without one uses ``"auto"``.
        A bandwidth > 0 or ``"auto"`` uses the paper's rule (Melo & Lopes
        Eqs. 5-6, as ``mdpm classify --sigma S|auto``)::

            nhat_a(x) = sum_{(x_i, b) in demo} exp(-D((x,a),(x_i,b)) / sigma) n_b(x_i) + alpha
            pi(x, a)  = nhat_a(x) / sum_b nhat_b(x)

        ``alpha``: None for the learner's own (1e-3 with the paper's rule).
        ``demo``: (state, action) pairs -- a list of tuples (indices or
        names) or a (k, 2) integer array; repeats count; may be empty.
        Returns pi, (n, m), the columns of ``mdpm classify``.  Rows whose
        largest values are equal within 1e-12 are ties (``?`` in the CLI's
        action column unless the tied actions are one action in effect):
        :meth:`policy` gives the decided action per state and -1 for those.
        """
        pi = self._f.classify(self._demo(demo), self._sigma(sigma), self._alpha(alpha))[0]
        return np.frombuffer(pi, dtype=np.float64).reshape(self.n_states, self.n_actions).copy()

    def policy(self, demo: Demo, sigma: Sigma = None, alpha: Optional[float] = None) -> np.ndarray:
        """The action column of ``mdpm classify``: per state the action of
        largest pi, or -1 where two or more actions share it within 1e-12
        and differ in effect (the CLI's ``?``: no decision, e.g. no
        demonstration in reach; tied actions that are one action in effect,
        D = 0 between them, give the first).  (n,) int64; arguments as
        :meth:`classify`."""
        act = self._f.classify(self._demo(demo), self._sigma(sigma), self._alpha(alpha))[1]
        return np.frombuffer(act, dtype=np.int64).copy()

    def sigma_auto(self, demo: Demo, alpha: float = 1e-3, details: bool = False) -> Any:
        """The bandwidth ``sigma="auto"`` picks for ``demo`` (docs/runtime.md)
        and the leave-one-out log-likelihood of the grid choice:
        ``(sigma, loglik)``.  An empty or one-state demonstration gets the
        grid's largest value.  ``details=True``: a dict with sigma,
        loo_sigma and loo_loglik (the leave-one-out choice alone), floor
        (the demonstration's spacing), floored and halved -- what ``mdpm
        classify`` reports on stderr."""
        c = self._f.sigma_auto(self._demo(demo), self._alpha(alpha))
        return c if details else (c["sigma"], c["loo_loglik"])

    def query(self, demo: Demo, strategy: Optional[str] = None, top: Optional[int] = None,
              scores: bool = False, sigma: Sigma = None, alpha: Optional[float] = None,
              seed: int = 1) -> Any:
        """The state to demonstrate next (Section 4.1), as ``mdpm query``.

        ``strategy``: None for the library's default (:data:`QUERY_DEFAULT`,
        ``"eer"``) or any name in :data:`STRATEGIES` (``mdpm query
        --strategy``).  ``seed`` fixes the random strategies; ``sigma`` and
        ``alpha`` as in :meth:`classify` (random and permutation use no
        sigma, so an empty demonstration needs none; the others choose one
        for it as ``--sigma auto`` does).

        Returns a state index.  ``top=K``: the K best states, best first, as
        a list (``mdpm query --top K``; K above n means n; fewer when fewer
        are eligible, one for ``"runtime"``).  ``scores=True``: (state,
        score) pairs (a pair for ``top=None``), the score printed by
        ``--top``: eer the expected reduction of misclassified states,
        variance (and runtime) the summed posterior variance, random and
        biased the sampling weight, permutation n minus the position.
        With the file's learner (``sigma=None``, ``alpha=None``) and the
        goal member serving, the default strategy ranks states by the goal
        member's expected error there instead, 1 - max_a pi(x, a) with
        actions of equal effect counted as one (``mdpm query`` does too;
        docs/runtime.md, "The goal member").
        """
        if strategy is None:
            code = _mdpm.QUERY_DEFAULT
        elif not isinstance(strategy, str) or _mdpm.strategy(strategy) < 0:
            raise ValueError(f"strategy must be one of {', '.join(STRATEGIES)}, got {strategy!r}")
        else:
            code = _mdpm.strategy(strategy)
        k = 1 if top is None else _count(top, "top", 1)
        seed = _count(seed, "seed", 0, 2**64 - 1)
        alpha = self._alpha(alpha)
        arr = self._demo(demo)
        s = self._sigma(sigma)
        if code in (_mdpm.strategy("random"), _mdpm.strategy("permutation")) and s >= 0:
            s = 1.0  # sigma plays no part (as in `mdpm query`)
        got = self._f.query(arr, code, s, alpha, seed, k)[0]
        if top is None:
            return got[0] if scores else got[0][0]
        return got if scores else [x for x, _ in got]

    def __reduce__(self):
        # the file's bytes (and a compile's statistics): pickle, deepcopy,
        # multiprocessing and joblib get an equal Metric
        return (Metric, (self._f.data, self._stats))

    def read_demo(self, path: PathLike) -> np.ndarray:
        """A demonstration file (formats/demo.md) read against this metric's
        names and counts, as ``mdpm classify`` reads one: :func:`read_demo`."""
        return read_demo(path, self)

    def convert(self, store: str, model: Optional[ModelLike] = None, ground: Any = None,
                precision: Optional[str] = None) -> Metric:
        """This metric in the other store, as ``mdpm convert IN --store S``.

        ``store="pairs"``: D for every pair of pairs (from a states store,
        derived by the runtime's solver; Ctrl-C is checked while it runs).
        ``store="states"``: d*, d0, rewards and transition rows; needs
        ``model``, the model the metric was compiled from (counts and hash
        must match: :class:`Error` otherwise), and for a metric with a user
        ground distance ``ground`` (an (n, n) array or a ground-distance
        file).  ``precision``: ``"f32"``, ``"u16"`` or ``"u8"`` (None: the
        file's); values are re-encoded from what this file stores.  Like the
        CLI, the result has no learner section.  Byte-equal to the CLI's
        output."""
        if store not in _STORE_CODES:
            raise ValueError(f"store must be pairs or states, got {store!r}")
        if precision is not None and precision not in _PRECISIONS:
            raise ValueError(f"precision must be f32, u16 or u8, got {precision!r}")
        core = None if model is None else _model_of(model)._m
        gm = None
        if ground is not None and store == "states":
            if model is None:
                raise ValueError("ground= needs model=")
            if isinstance(ground, (str, bytes, os.PathLike)):
                gm = _mdpm.ground_read(core, os.fspath(ground))
            else:
                gm = _ground_matrix(ground, self.n_states)
        data = self._f.convert(_STORE_CODES[store], 0 if precision is None else _PRECISIONS[precision],
                               core, gm)
        return Metric(data)

    def export_c(self, name: Optional[str] = None, source: Optional[PathLike] = None) -> str:
        """The C header ``mdpm export-c`` prints for this file (the bytes as
        an 8-byte aligned static array ``name`` and ``NAME_LEN``), as a str.

        ``name``: a C identifier that is not a keyword and not reserved
        (ValueError otherwise); None derives it from ``source`` as the CLI
        derives it from the path.  ``source``: the file name the comment
        names (default: the name the Metric was loaded from, else
        ``"metric"``).  Equal, byte for byte, to ``mdpm export-c SOURCE
        [--name NAME]`` on the saved file."""
        src = self._name if source is None else os.fspath(source)
        if not src:
            src = "metric"
        if name is None:
            base = os.fsencode(src).rsplit(b"/", 1)[-1]
            ident = ""
            for byte in base:  # byte by byte, as the CLI
                if byte == 0x2E or len(ident) + 1 >= 96:
                    break
                ch = chr(byte)
                ident += ch if ch.isascii() and ch.isalnum() else "_"
            if _bad_ident(ident):
                ident = "m_" + ident
        else:
            if not isinstance(name, str):
                raise TypeError(f"name must be a str, not {type(name).__name__}")
            why = _bad_ident(name)
            if why:
                raise ValueError(f"name must be a C identifier that is not a keyword or reserved, got "
                                 f"{name!r} ({why})")
            ident = name
        up = ident.upper()
        data = self._f.data
        n, m = self.n_states, self.n_actions
        states = ""
        if self._h["states_store"] is not None:
            states = (f"/* States store: open with mdpm_rt_open_states(&metric, {ident}.bytes, {up}_LEN,\n"
                      f" * work, sizeof work), work {up}_WORKSPACE bytes aligned for a pointer\n"
                      f" * (docs/runtime.md); mdpm_rt_open refuses it (MDPM_ERR_STORE). */\n"
                      f"#define {up}_MAX_SUPPORT {self._h['states_store']['max_support']}u\n"
                      f"#define {up}_WORKSPACE MDPM_RT_STATES_WORKSPACE({up}_MAX_SUPPORT)\n\n")
        s_ = lambda k: "" if k == 1 else "s"
        comment = _mdpm.escape(src).replace("*/", "* /")
        out = [f"/* Generated by mdpm export-c from {comment}: {n} state{s_(n)}, {m} action{s_(m)}, "
               f"{self.info['precision']},\n"
               f" * metric file format {_mdpm.FORMAT_MAJOR}.  Open with\n"
               f" *     mdpm_rt_open(&metric, {ident}.bytes, {up}_LEN);\n"
               " * The union keeps the bytes 8-byte aligned.  A header: the array is\n"
               " * static, so every .c file that includes it may use it (a file that\n"
               " * does not costs nothing; one that does, its own copy). */\n"
               f"#ifndef MDPM_EXPORT_{up}_H\n#define MDPM_EXPORT_{up}_H\n\n"
               "#include <stdint.h>\n\n"
               "#ifndef MDPM_EXPORT_UNUSED\n"
               "#if defined(__GNUC__) || defined(__clang__)\n"
               "#define MDPM_EXPORT_UNUSED __attribute__((unused))\n"
               "#else\n#define MDPM_EXPORT_UNUSED\n#endif\n#endif\n\n"
               f"#define {up}_LEN {len(data)}u\n\n{states}"
               f"static const union {{\n    uint8_t bytes[{len(data)}];\n    uint64_t align_;\n}} {ident} "
               "MDPM_EXPORT_UNUSED = {{"]
        for i, b in enumerate(data):
            out.append(f"{' ' if i % 12 else chr(10) + '    '}0x{b:02x}{',' if i + 1 < len(data) else ''}")
        out.append(f"\n}}}};\n\n#endif /* MDPM_EXPORT_{up}_H */\n")
        return "".join(out)

    def __repr__(self):
        return (f"<mdpm.Metric: {self.n_states} states, {self.n_actions} actions, "
                f"{self.info['precision']}, {self._h['iterations']} iterations>")


def load(path: PathLike) -> Metric:
    """Read and validate a metric file: :meth:`Metric.load`."""
    return Metric.load(path)


# ---------------------------------------------------------------- solve

#: gamma of :func:`solve` when the model has no ``discount:`` line
SOLVE_GAMMA = 0.95

#: The rewards ``reward=`` may draw (``mdpm solve --reward``): r(x) ~ U[0,1)
#: at every state, 1 at one state, or U[0,1) at max(1, round(n/10)) states.
REWARDS = ("uniform", "goal", "sparse")

#: Actions within this of the best Q are optimal (``mdpm solve --tie``'s default).
TIE_TOL = 1e-7

#: What :func:`solve` returns with ``details=True``: Q (n, m), V (n,),
#: sweeps (value-iteration sweeps done), optimal (n, m) bool (actions within
#: ``tie`` of the best, the CLI's ``optimal`` column), gamma (used).
class Solution(NamedTuple):
    Q: np.ndarray
    V: np.ndarray
    sweeps: int
    optimal: np.ndarray
    gamma: float


def _solve_gamma(model, gamma, what="gamma"):
    if gamma is None:
        d = model.discount
        if d is not None and not d < 1:
            raise ValueError(f"the model has discount: {d:g}; value iteration needs a discount "
                             "below 1: give gamma")
        gamma = d if d is not None else SOLVE_GAMMA
    g = _real(gamma, what)
    if not 0 <= g < 1:
        raise ValueError(f"gamma must be in [0, 1) for value iteration, got {g}")
    return g


def _reward_code(reward):
    if reward is None:
        return -1
    if reward not in REWARDS:
        raise ValueError(f"reward must be None or one of {', '.join(REWARDS)}, got {reward!r}")
    return REWARDS.index(reward)


def _truth(model, gamma, tol, max_iter, reward, seed, tie):
    Q, V, it, opt, drew = _mdpm.solve(model._m, gamma, tol, max_iter, reward, seed, tie)
    n, m = model.n_states, model.n_actions
    return (np.frombuffer(Q, dtype=np.float64).reshape(n, m).copy(),
            np.frombuffer(V, dtype=np.float64).copy(), it,
            np.frombuffer(opt, dtype=np.uint8).reshape(n, m).astype(bool), drew)


def solve(model: ModelLike, gamma: Optional[float] = None, tol: float = 1e-10, max_iter: int = 10_000_000,
          details: bool = False, reward: Optional[str] = None, seed: int = 1,
          tie: float = TIE_TOL) -> Union[np.ndarray, Solution]:
    """Optimal Q values by value iteration (the solver of ``mdpm solve``).

    ``Q[s, a] = r[s, a] + gamma sum_t P[s, a, t] V(t)``, ``V = Q.max(1)``,
    iterated until |V - V*| <= ``tol``.  ``gamma``: None for the model's
    ``discount:`` when it has one (as ``mdpm solve``; a discount of 1 is
    refused, value iteration needs gamma < 1), else 0.95.  Rewards are the
    model's own (all zero gives Q = 0); ``reward`` one of :data:`REWARDS`
    draws one with ``seed`` instead (``mdpm solve --reward KIND --seed S``).
    Returns Q, (n, m) float64; ``details=True`` a :data:`Solution` (Q, V,
    sweeps, optimal, gamma) with ``optimal`` the actions within ``tie`` of
    the best (``mdpm solve``'s last column).  Ctrl-C raises
    ``KeyboardInterrupt`` between sweeps.
    """
    model = _model_of(model)
    g = _solve_gamma(model, gamma)
    t = _real(tol, "tol")
    if not (t > 0 and math.isfinite(t)):
        raise ValueError(f"tol must be > 0, got {t}")
    tie = _real(tie, "tie")
    if not tie >= 0:
        raise ValueError(f"tie must be >= 0, got {tie}")
    Q, V, it, opt, _ = _truth(model, g, t, _count(max_iter, "max_iter", 1), _reward_code(reward),
                              _count(seed, "seed", 0, 2**64 - 1), tie)
    return Solution(Q, V, it, opt, g) if details else Q


# ------------------------------------------- generators and demonstrations

def _range(v, what, conv):
    if isinstance(v, tuple):
        if len(v) != 2:
            raise ValueError(f"{what} must be a number or a (lo, hi) pair, got {v!r}")
        lo, hi = conv(v[0], what), conv(v[1], what)
    else:
        lo = hi = conv(v, what)
    if lo > hi:
        raise ValueError(f"{what} range {v!r} is empty")
    return lo, hi


def gen(kind: str, states: Union[int, tuple[int, int]] = (20, 60), actions: Union[int, tuple[int, int]] = (4, 10),
        branch: Union[float, tuple[float, float]] = (0.2, 0.4), seed: int = 1, width: Optional[int] = None,
        height: Optional[int] = None, slip: float = 0.0, link: float = 0.3) -> Model:
    """A seeded model from ``mdpm gen`` (docs/generators.md), the same model
    as reading the file ``mdpm gen`` writes (the text, the tables and the
    hash are equal).

    * ``gen("random", states=, actions=, branch=, seed=)``: the paper's random
      MDPs; each of states, actions, branch is a number or a (lo, hi) range
      drawn from with the seed (``--states 20:60`` is ``states=(20, 60)``).
    * ``gen("grid", width=W, height=H, slip=P)``: a W x H grid world.
    * ``gen("clusters", link=P)``: eight 3x3 clusters joined by doors.
    """
    if kind not in ("random", "grid", "clusters"):
        raise ValueError(f"kind must be random, grid or clusters, got {kind!r}")
    slo, shi = _range(states, "states", lambda x, w: _count(x, w))
    alo, ahi = _range(actions, "actions", lambda x, w: _count(x, w))
    blo, bhi = _range(branch, "branch", _real)
    seed = _count(seed, "seed")
    w = h = 0
    if kind == "grid":
        if width is None or height is None:
            raise ValueError("gen('grid') needs width and height (>= 1)")
        w, h = _count(width, "width", 1), _count(height, "height", 1)
    core = _mdpm.gen(("random", "grid", "clusters").index(kind), slo, shi, alo, ahi, blo, bhi, seed,
                     w, h, _real(slip, "slip"), _real(link, "link"))
    # the file `mdpm gen` writes, read back: its text hash, as the CLI's
    return Model.parse(core.write(), filename=f"<mdpm gen {kind}>")


def demo(model: ModelLike, count: Optional[int] = None, fraction: Optional[float] = None, eta: float = 0.0,
         seed: int = 1, reward: Optional[str] = None, gamma: Optional[float] = None) -> np.ndarray:
    """A demonstration sampled from the model's optimal policy, as ``mdpm demo``.

    Exactly one of ``count`` (states to demonstrate; above n gives every
    state once, with a warning) and ``fraction`` (round(F n) states, F in
    (0, 1]).  States are drawn uniformly without replacement, each labelled
    with an optimal action (uniform among ties) or, with ``eta`` > 0, by the
    Boltzmann rule of Eq. (2).  The policy is value iteration at ``gamma``
    (None: the model's ``discount:``, else 0.95) on the model's rewards; a
    model without rewards is solved for a drawn one (``reward``, default
    ``"uniform"``, with ``seed``) with a warning, as the CLI.  Returns a
    (k, 2) int64 array of (state, action) rows in the CLI's order.
    """
    model = _model_of(model)
    n, m = model.n_states, model.n_actions
    if (count is None) == (fraction is None):
        raise ValueError("give exactly one of count and fraction")
    if count is not None:
        c = _count(count, "count", 1, 2**64 - 1)
        if c > n:
            warnings.warn(f"count {c} is more than the model's {n} states: each is demonstrated once",
                          UserWarning, stacklevel=2)
        k = min(c, n)
    else:
        f = _real(fraction, "fraction")
        if not 0 < f <= 1:
            raise ValueError(f"fraction must be in (0, 1], got {f}")
        k = max(1, int(math.floor(f * n + 0.5)))  # lround
    e = _real(eta, "eta")
    if not e >= 0:
        raise ValueError(f"eta must be >= 0, got {e}")
    g = _solve_gamma(model, gamma)
    seed = _count(seed, "seed", 0, 2**64 - 1)
    code = -2 if reward is None else _reward_code(reward)
    Q, _V, _it, opt, drew = _truth(model, g, 1e-10, 10_000_000, code, seed, TIE_TOL)
    if drew and reward is None:
        warnings.warn("the model has no rewards (every R is 0): solving for a drawn reward "
                      f"(reward='uniform', seed {seed}); give reward= to choose the kind",
                      UserWarning, stacklevel=2)
    st, ac = _mdpm.demo_sample(n, m, k, Q.tobytes(), opt.astype(np.uint8).tobytes(), e, seed)
    return np.stack([np.frombuffer(st, dtype=np.uint32), np.frombuffer(ac, dtype=np.uint32)],
                    axis=1).astype(np.int64)


def _names_of(like):
    if isinstance(like, Model):
        return like.n_states, like.n_actions, like.states, like.actions
    if isinstance(like, Metric):
        return like.n_states, like.n_actions, like.state_names, like.action_names
    raise TypeError(f"the demonstration's names come from an mdpm.Model or mdpm.Metric, not "
                    f"{type(like).__name__}")


def _demo_rows(pairs, counts, m):
    p = np.frombuffer(pairs, dtype=np.uint32).astype(np.int64)
    c = np.frombuffer(counts, dtype=np.uint32).astype(np.int64)
    p = np.repeat(p, c)
    return np.stack([p // m, p % m], axis=1)


def read_demo(path: PathLike, like: Union[Model, Metric]) -> np.ndarray:
    """Read a demonstration file (formats/demo.md: ``state action`` per
    line, names or indices, ``#`` comments) with the library's reader, as
    ``mdpm classify`` and ``mdpm score --demo`` read one, against the names
    and counts of ``like`` (a :class:`Model` or :class:`Metric`).

    Returns a (k, 2) int64 array of (state, action) rows, each distinct pair
    in the order it first appears, repeated as often as the file shows it
    (what :meth:`Metric.classify` counts).  :class:`ParseError` with file,
    line and column for a malformed line; ``OSError`` when unreadable."""
    n, m, sn, an = _names_of(like)
    pairs, counts = _mdpm.demo_read(os.fspath(path), None, "", n, m, sn, an)
    return _demo_rows(pairs, counts, m)


def parse_demo(text: Union[str, bytes], like: Union[Model, Metric], filename: str = "<string>") -> np.ndarray:
    """:func:`read_demo` on text (str or bytes); ``filename`` for messages."""
    if isinstance(text, str):
        text = text.encode("utf-8")
    n, m, sn, an = _names_of(like)
    pairs, counts = _mdpm.demo_read(None, bytes(text), str(filename), n, m, sn, an)
    return _demo_rows(pairs, counts, m)


def score(model: ModelLike, policy: npt.ArrayLike, demo: Optional[Demo] = None,
          gamma: Optional[float] = None) -> dict[str, Any]:
    """Score a policy against the model's optimal policy, as ``mdpm score --json``.

    ``policy``: (n,) actions, -1 for a tie (:meth:`Metric.policy`'s output,
    the ``?`` of ``mdpm classify``).  ``demo``: None, or the demonstration
    ((k, 2) rows or pairs) whose states are left out of ``undemonstrated``
    and the two baselines.  The model is solved with its own rewards at
    ``gamma`` (None: its ``discount:``, else 0.95), |V - V*| <= 1e-10; a
    state is correct when its action is optimal (within 1e-7 of the best Q),
    and where every action is optimal every answer is, -1 included.

    Returns a dict: states, undemonstrated_states, all, undemonstrated (nan
    without a demo or when it shows every state), best_constant and
    best_constant_action (the best single action over the undemonstrated
    states, lowest index among equals; None when there are none),
    uniform_random (the expected rate of a uniformly random action), gamma.
    """
    model = _model_of(model)
    n, m = model.n_states, model.n_actions
    if not np.any(model.r != 0):
        raise Error("the model has no rewards (every R is 0): nothing to score against")
    g = _solve_gamma(model, gamma)
    act = np.asarray(policy)
    if act.dtype.kind not in "iu" or act.shape != (n,):
        raise ValueError(f"policy must be (n,) = ({n},) integer actions (-1 for a tie), got "
                         f"{act.dtype} {act.shape}")
    act = act.astype(np.int64)
    if np.any((act < -1) | (act >= m)):
        i = int(np.flatnonzero((act < -1) | (act >= m))[0])
        raise ValueError(f"policy[{i}] = {act[i]} is not an action 0..{m - 1} or -1")
    mark = np.zeros(n, dtype=bool)
    if demo is not None:
        rows = np.asarray(demo, dtype=np.int64).reshape(-1, 2) if len(demo) else np.zeros((0, 2), np.int64)
        if np.any((rows[:, 0] < 0) | (rows[:, 0] >= n)):
            raise ValueError("demo names a state outside the model")
        mark[rows[:, 0]] = True
    _Q, _V, _it, opt, _ = _truth(model, g, 1e-10, 10_000_000, -1, 1, TIE_TOL)
    k = opt.sum(axis=1)
    correct = (k == m) | ((act >= 0) & opt[np.arange(n), np.maximum(act, 0)])
    un = ~mark
    nu = int(un.sum())
    hits = opt[un].sum(axis=0)
    top = int(np.argmax(hits)) if m else 0
    nan = float("nan")
    return {
        "states": n, "undemonstrated_states": nu, "gamma": g,
        "all": float(correct.sum()) / n if n else 0.0,
        "undemonstrated": float(correct[un].sum()) / nu if demo is not None and nu else nan,
        "best_constant": float(hits[top]) / nu if nu else nan,
        "best_constant_action": top if nu else None,
        "uniform_random": float(k[un].sum()) / (nu * m) if nu else nan,
    }


_C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while _Alignas _Alignof _Atomic _Bool _Complex _Generic "
    "_Imaginary _Noreturn _Static_assert _Thread_local".split())


def _bad_ident(s):
    """Why ``s`` cannot name an exported array (None: it can), as the CLI."""
    if not s or len(s) >= 100 or s[0].isdigit():
        return "not a C identifier"
    if any(not ((c.isascii() and c.isalnum()) or c == "_") for c in s):
        return "not a C identifier"
    if s in _C_KEYWORDS:
        return "a C keyword"
    if s[0] == "_":
        return "reserved: an identifier that begins with '_' is the implementation's at file scope"
    return None


# ----------------------------------------------- scikit-learn style adapter

class MetricClassifier:
    """The learner of a compiled metric as a scikit-learn classifier over
    states (docs/python.md, "scikit-learn"): ``X`` holds state indices
    ((k,) or (k, 1)), ``y`` the demonstrated actions.

    ``fit(X, y)`` keeps the demonstration; ``predict_proba(X)`` is
    :meth:`Metric.classify` at those states (columns :attr:`classes_`, every
    action of the metric); ``predict(X)`` is :meth:`Metric.policy` -- the
    CLI's decision, -1 for a tie, which never equals a label, so ``score``
    counts it wrong.  ``sigma`` and ``alpha`` as in :meth:`Metric.classify`
    (None: the file's learner), so ``GridSearchCV(MetricClassifier(met),
    {"sigma": [...]})`` chooses a bandwidth by cross-validation.  No
    scikit-learn import: ``get_params``/``set_params`` follow its estimator
    protocol (``clone`` deep-copies the metric through its bytes).
    """

    _estimator_type = "classifier"  # scikit-learn's is_classifier (stratified folds)

    def __init__(self, metric: Optional[Metric] = None, sigma: Sigma = None,
                 alpha: Optional[float] = None) -> None:
        self.metric = metric
        self.sigma = sigma
        self.alpha = alpha

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        return {"metric": self.metric, "sigma": self.sigma, "alpha": self.alpha}

    def set_params(self, **params: Any) -> MetricClassifier:
        for k, v in params.items():
            if k not in ("metric", "sigma", "alpha"):
                raise ValueError(f"MetricClassifier has no parameter {k!r}")
            setattr(self, k, v)
        return self

    def _states(self, X: npt.ArrayLike) -> np.ndarray:
        if not isinstance(self.metric, Metric):
            raise TypeError("MetricClassifier needs metric=, an mdpm.Metric")
        x = np.asarray(X)
        if x.ndim == 2 and x.shape[1] == 1:
            x = x[:, 0]
        if x.ndim != 1 or (x.size and x.dtype.kind not in "iuf"):
            raise ValueError(f"X must be state indices, shape (k,) or (k, 1), got {x.shape}")
        xi = x.astype(np.int64)
        if x.size and (np.any(xi != x) or xi.min() < 0 or xi.max() >= self.metric.n_states):
            raise ValueError(f"X must hold state indices 0..{self.metric.n_states - 1}")
        return xi

    def fit(self, X: npt.ArrayLike, y: npt.ArrayLike) -> MetricClassifier:
        xs = self._states(X)
        ys = np.asarray(y)
        if ys.shape != xs.shape:
            raise ValueError(f"y must have one action per state, {xs.shape}, got {ys.shape}")
        self.demo_ = np.stack([xs, ys.astype(np.int64)], axis=1) if xs.size else np.zeros((0, 2), np.int64)
        self.classes_ = np.arange(self.metric.n_actions)
        return self

    def predict_proba(self, X: npt.ArrayLike) -> np.ndarray:
        return self.metric.classify(self.demo_, self.sigma, self.alpha)[self._states(X)]

    def predict(self, X: npt.ArrayLike) -> np.ndarray:
        return self.metric.policy(self.demo_, self.sigma, self.alpha)[self._states(X)]

    def score(self, X: npt.ArrayLike, y: npt.ArrayLike) -> float:
        return float(np.mean(self.predict(X) == np.asarray(y)))

    def __repr__(self) -> str:
        return f"MetricClassifier(metric={self.metric!r}, sigma={self.sigma!r}, alpha={self.alpha!r})"


#: :func:`compile` under a name that does not shadow the builtin
#: ``compile``: ``from mdpm import *`` exports this one (``mdpm.compile``
#: is the same function).
compile_metric = compile
