#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""learn_study.py -- the default learner measured end to end through the CLI.

For each world below (built here, fixed seeds) the script writes the MDP as a
Cassandra file, compiles its metric with

  * the current mdpm (`mdpm compile MODEL -o M -q`: the default learner,
    which simulates goal tasks and stores the kernel that generalized best),
  * the current mdpm with `--learner paper` (no learner section: classify
    then uses the paper's rule, Eqs. (5)-(6), with --sigma auto),
  * the old default, an mdpm built from 9e38884 (before the learner), if given,

then draws demonstrations of 10/20/40 % of the non-terminal states (uniform
states without replacement, each labelled with a uniformly random optimal
action), runs `mdpm classify METRIC DEMO` (no flags) on each metric and scores
the policy on the undemonstrated non-terminal states against the optimal
action sets ('?' -- a tie -- is wrong).  Baselines computed here: the most
frequent demonstrated action, the nearest demonstrated state in hops of the
undirected support graph, and the best constant action (an oracle that sees
the answers: context only, not a competitor).

Worlds are TUNING (the ones the kernels were designed on), HELD-OUT (not
used for the kernels' design; but obst10 and lake8, where the first version
of the learner lost, prompted two of its later changes: docs/results.md,
"The default learner against simple baselines"; the goal member's design
saw both groups) or FRESH (added with the goal member and never used to
change anything).  Output: markdown on stdout (progress on stderr).

  /usr/bin/python3 experiments/learn_study.py [--trials T] [--quick]
      [--mdpm PATH] [--old PATH|none] [--worlds a,b,...] [--keep DIR]

Needs numpy only.  One process; compiles run with --threads 1 (and without
-q: the kernel the compile chose is read from its stderr).  Both binaries
are copied into the temp dir first, so a rebuild of a shared build
directory during the study neither breaks it nor mixes versions.  About
10 minutes for --trials 300 on 2 shared cores.
"""
import argparse
import filecmp
import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import zlib
from collections import deque

import numpy as np

# --------------------------------------------------------------------------
# worlds: each a dict(P (n,m,n), R (n,m) expected reward, gamma, terminal
# (bool n), states, actions)

MOVES = {'north': (-1, 0), 'south': (1, 0), 'east': (0, 1), 'west': (0, -1)}
ACTS = ['north', 'south', 'east', 'west']
PERP = {'north': ('east', 'west'), 'south': ('east', 'west'),
        'east': ('north', 'south'), 'west': ('north', 'south')}


def grid(W, H, walls=(), goals=(), holes=(), slip=0.0, step=0.0, goal_r=1.0,
         hole_r=0.0, gamma=0.95, cliff_reset=None, slip_mode='perp'):
    """W columns x H rows; cells (r, c).  slip_mode 'perp': the intended move
    with 1-slip, each perpendicular one with slip/2; 'frozen': 1/3 each of
    the intended and the two perpendicular moves (gymnasium FrozenLake).
    Goals and holes are absorbing (terminal); with cliff_reset a move into a
    hole costs hole_r and teleports to cliff_reset (CliffWalking)."""
    walls = set(walls)
    cells = [(r, c) for r in range(H) for c in range(W) if (r, c) not in walls]
    idx = {rc: i for i, rc in enumerate(cells)}
    n, m = len(cells), 4
    P = np.zeros((n, m, n))
    R = np.zeros((n, m))
    term = np.zeros(n, bool)
    for rc in list(goals) + list(holes):
        term[idx[rc]] = True

    def dest(rc, a):
        dr, dc = MOVES[a]
        t = (rc[0] + dr, rc[1] + dc)
        return t if t in idx else rc

    for rc, i in idx.items():
        for ai, a in enumerate(ACTS):
            if term[i]:
                P[i, ai, i] = 1
                continue
            if slip_mode == 'perp':
                outs = [(a, 1 - slip)] + [(b, slip / 2) for b in PERP[a]]
            else:
                outs = [(a, 1 / 3)] + [(b, 1 / 3) for b in PERP[a]]
            for b, p in outs:
                if p == 0:
                    continue
                t = dest(rc, b)
                if cliff_reset is not None and t in holes:
                    R[i, ai] += p * hole_r
                    t = cliff_reset
                j = idx[t]
                P[i, ai, j] += p
                r = step
                if t in goals:
                    r += goal_r
                elif t in holes:
                    r += hole_r
                R[i, ai] += p * r
    names = ['r%dc%d' % rc for rc in cells]
    return dict(P=P, R=R, gamma=gamma, terminal=term, states=names, actions=list(ACTS))


def rooms(size=11, doors=None, goal=None, gamma=0.95, slip=0.0):
    """Sutton's four rooms on a size x size square, walls through the middle."""
    h = size // 2
    walls = set()
    for i in range(size):
        walls.add((h, i))
        walls.add((i, h))
    if doors is None:
        doors = [(h, h // 2), (h, h + 1 + h // 2), (h // 2, h), (h + 1 + h // 2, h)]
    for d in doors:
        walls.discard(d)
    if goal is None:
        goal = (size - 1, size - 1)
    assert goal not in walls
    return grid(size, size, walls=walls, goals=[goal], gamma=gamma, slip=slip)


def obstacles(W, H, frac, seed, gamma=0.95, slip=0.0):
    """Random walls (each cell with probability frac), a random goal; cells
    not connected to the goal become walls."""
    rng = np.random.default_rng(seed)
    while True:
        walls = {(r, c) for r in range(H) for c in range(W) if rng.random() < frac}
        goal = (int(rng.integers(H)), int(rng.integers(W)))
        walls.discard(goal)
        free = {(r, c) for r in range(H) for c in range(W) if (r, c) not in walls}
        seen = {goal}
        st = [goal]
        while st:
            r, c = st.pop()
            for dr, dc in MOVES.values():
                t = (r + dr, c + dc)
                if t in free and t not in seen:
                    seen.add(t)
                    st.append(t)
        walls |= free - seen
        if len(seen) > W * H // 2:
            return grid(W, H, walls=walls, goals=[goal], gamma=gamma, slip=slip)


def cliff(W, H, gamma=0.95):
    """CliffWalking: start bottom-left, goal bottom-right, the cells between
    them a cliff (-100 and back to the start), -1 per step."""
    start = (H - 1, 0)
    goal = (H - 1, W - 1)
    holes = [(H - 1, c) for c in range(1, W - 1)]
    w = grid(W, H, goals=[goal], holes=holes, step=-1.0, goal_r=0.0, hole_r=-100.0,
             gamma=gamma, cliff_reset=start)
    return w   # the cliff cells: unreachable, absorbing, terminal


def lake(W, H, holes, slip_mode='frozen', slip=0.0, gamma=0.95):
    """FrozenLake: goal bottom-right (+1), holes absorbing (0)."""
    goal = (H - 1, W - 1)
    return grid(W, H, goals=[goal], holes=holes, slip=slip, gamma=gamma, slip_mode=slip_mode)


def lake_map(rows, gamma=0.95):
    holes = [(r, c) for r, row in enumerate(rows) for c, ch in enumerate(row) if ch == 'H']
    assert rows[-1][-1] == 'G'
    return lake(len(rows[0]), len(rows), holes, gamma=gamma)


def taxi(W, locs, walls_v=(), gamma=0.95):
    """Taxi on W x W; locs: the pick-up/drop-off cells; state (r, c, p, d):
    passenger at locs[p] or in the taxi (p = K), destination locs[d].  -1
    per step, -10 for a wrong pickup/dropoff, +20 for delivery (then an
    absorbing 'done' state)."""
    K = len(locs)
    states = [(r, c, p, d) for r in range(W) for c in range(W)
              for p in range(K + 1) for d in range(K)]
    idx = {s: i for i, s in enumerate(states)}
    n = len(states) + 1
    sink = n - 1
    acts = ['south', 'north', 'east', 'west', 'pickup', 'dropoff']
    P = np.zeros((n, 6, n))
    R = np.zeros((n, 6))
    term = np.zeros(n, bool)
    term[sink] = True
    P[sink, :, sink] = 1
    blocked = set(walls_v) | {(b, a) for a, b in walls_v}
    for s, i in idx.items():
        r, c, p, d = s
        for ai, a in enumerate(acts):
            nr, nc, np_, rew = r, c, p, -1.0
            done = False
            if a == 'south':
                nr = min(r + 1, W - 1)
            elif a == 'north':
                nr = max(r - 1, 0)
            elif a == 'east':
                if ((r, c), (r, c + 1)) not in blocked:
                    nc = min(c + 1, W - 1)
            elif a == 'west':
                if ((r, c), (r, c - 1)) not in blocked:
                    nc = max(c - 1, 0)
            elif a == 'pickup':
                if p < K and (r, c) == locs[p]:
                    np_ = K
                else:
                    rew = -10.0
            else:
                if p == K and (r, c) == locs[d]:
                    done = True
                    rew = 20.0
                elif p == K and (r, c) in locs:
                    np_ = locs.index((r, c))
                else:
                    rew = -10.0
            j = sink if done else idx[(nr, nc, np_, d)]
            P[i, ai, j] = 1
            R[i, ai] = rew
    names = ['t%d%d_p%d_d%d' % s for s in states] + ['done']
    return dict(P=P, R=R, gamma=gamma, terminal=term, states=names, actions=acts)


def random_mdp(n, m, seed, lo=0.2, hi=0.4, reward='goal', gamma=0.95):
    """Each (x, a) moves to a random 20-40 % of the states with random
    weights; reward 1 in one random state ('goal') or uniform per state."""
    rng = np.random.default_rng(seed)
    P = np.zeros((n, m, n))
    for x in range(n):
        for a in range(m):
            k = max(1, min(n, int(round((lo + (hi - lo) * rng.random()) * n))))
            succ = rng.choice(n, k, replace=False)
            w = 0.05 + rng.random(k)
            P[x, a, succ] = w / w.sum()
    if reward == 'goal':
        rs = np.zeros(n)
        rs[rng.integers(n)] = 1
    else:
        rs = rng.random(n)
    R = np.repeat(rs[:, None], m, 1)
    return dict(P=P, R=R, gamma=gamma, terminal=np.zeros(n, bool),
                states=['s%d' % i for i in range(n)], actions=['a%d' % a for a in range(m)])


def two_goals(W, H, a, b, rb, gamma=0.95):
    """Two absorbing exits, a worth 1 and b worth rb < 1: near b the better
    action heads for b, farther away for a -- no single state is the task."""
    return grid(W, H, goals=[a], holes=[b], hole_r=rb, gamma=gamma)


def terrain(W, H, seed, mud=0.3, cost=4.0, gamma=0.95):
    """A goal and random mud cells that cost `cost` more to enter than the
    others (-1): the task's reward is spread over many states."""
    rng = np.random.default_rng(seed)
    goal = (0, W - 1)
    w = grid(W, H, goals=[goal], step=-1.0, goal_r=0.0, gamma=gamma)
    cells = [(r, c) for r in range(H) for c in range(W)]
    muds = {rc for rc in cells if rc != goal and rng.random() < mud}
    idx = {rc: i for i, rc in enumerate(cells)}
    for rc in muds:
        j = idx[rc]
        w['R'] -= cost * w['P'][:, :, j]
    return w


def random_sa(n, m, seed, gamma=0.95):
    """Random MDP whose reward is uniform per state-action pair."""
    w = random_mdp(n, m, seed, gamma=gamma)
    w['R'] = np.random.default_rng(seed + 1000).random((n, m))
    return w


def q_opt(w, tol=1e-10):
    P, R, g = w['P'], w['R'], w['gamma']
    V = np.zeros(P.shape[0])
    while True:
        V2 = (R + g * P @ V).max(1)
        if np.abs(V2 - V).max() < tol * (1 - g):
            V = V2
            break
        V = V2
    return R + g * P @ V


def optimal_sets(w, tie=1e-7):
    Q = q_opt(w)
    return Q >= Q.max(1, keepdims=True) - tie * max(1.0, np.abs(Q).max())


def write_cassandra(w, path):
    P, R = w['P'], w['R']
    n, m, _ = P.shape
    with open(path, 'w') as f:
        f.write('discount: %r\nvalues: reward\n' % w['gamma'])
        f.write('states: %s\nactions: %s\n' % (' '.join(w['states']), ' '.join(w['actions'])))
        for x in range(n):
            for a in range(m):
                for y in np.nonzero(P[x, a])[0]:
                    f.write('T: %d : %d : %d %.17g\n' % (a, x, y, P[x, a, y]))
        for x in range(n):
            for a in range(m):
                if R[x, a] != 0:
                    f.write('R: %d : %d : * : * %.17g\n' % (a, x, R[x, a]))


FROZEN8 = ["SFFFFFFF", "FFFFFFFF", "FFFHFFFF", "FFFFFHFF",
           "FFFHFFFF", "FHHFFFHF", "FHFFHFHF", "FFFHFFFG"]

# name -> (kind, builder, note).  The tuning worlds are exactly the ones the
# defaults (kernels, bandwidth grids, the simulation) were designed on.
WORLDS = [
    ('grid6', 'tuning', lambda: grid(6, 6, goals=[(5, 5)]), 'det. grid, goal corner'),
    ('grid7x5c', 'tuning', lambda: grid(7, 5, goals=[(2, 3)]), 'det. grid, goal centre'),
    ('obst8', 'tuning', lambda: obstacles(8, 8, 0.2, 1), 'random walls 20 %'),
    ('rooms9', 'tuning', lambda: rooms(9), 'four rooms'),
    ('cliff8x4', 'tuning', lambda: cliff(8, 4), 'cliff walking'),
    ('slip5', 'tuning', lambda: grid(5, 5, goals=[(4, 4)], slip=0.2), 'slippery grid 0.2'),
    ('lake4', 'tuning', lambda: lake(4, 4, holes=[(1, 1), (1, 3), (2, 3), (3, 0)]), 'FrozenLake 4x4'),
    ('taxi3', 'tuning', lambda: taxi(3, [(0, 0), (0, 2), (2, 0)]), 'taxi 3x3, 3 stands'),
    ('rand30', 'tuning', lambda: random_mdp(30, 5, 7), 'random, goal reward'),
    ('rand40u', 'tuning', lambda: random_mdp(40, 6, 8, reward='uniform'), 'random, uniform rewards'),
    # held out: never used while designing the learner
    ('grid9x6cost', 'held-out', lambda: grid(9, 6, goals=[(0, 8)], step=-1.0, goal_r=0.0),
     'det. grid, goal top-right, -1/step'),
    ('obst10', 'held-out', lambda: obstacles(10, 10, 0.25, 5), 'random walls 25 %'),
    ('rooms11', 'held-out', lambda: rooms(11, goal=(1, 8)), 'four rooms, goal in the NE room'),
    ('cliff12x4', 'held-out', lambda: cliff(12, 4), 'CliffWalking 4x12'),
    ('slip6', 'held-out', lambda: grid(6, 6, goals=[(0, 0)], slip=0.3), 'slippery grid 0.3, goal (0,0)'),
    ('lake5', 'held-out', lambda: lake(5, 5, holes=[(0, 3), (1, 1), (2, 3), (3, 0), (3, 2)]),
     'FrozenLake 5x5 (own holes)'),
    ('lake8', 'held-out', lambda: lake_map(FROZEN8), 'FrozenLake 8x8 (gymnasium map)'),
    ('taxi4', 'held-out', lambda: taxi(4, [(0, 0), (0, 3), (3, 0), (3, 3)]), 'taxi 4x4, 4 stands'),
    ('rand25', 'held-out', lambda: random_mdp(25, 4, 11), 'random, goal reward'),
    ('rand50u', 'held-out', lambda: random_mdp(50, 8, 12, reward='uniform'), 'random, uniform rewards'),
    ('rand35', 'held-out', lambda: random_mdp(35, 5, 13), 'random, goal reward'),
    # fresh: added with the goal member, after it was designed on the 21
    # worlds above (all of which its design saw), never used to change it.
    # Four whose task is not "reward in one state" (two exits of different
    # worth, terrain costs, rewards per state-action pair), where that
    # member must stand down, then more of every kind
    ('exits7', 'fresh', lambda: two_goals(7, 7, (0, 6), (6, 0), 0.6), 'two exits, worth 1 and 0.6'),
    ('mud8', 'fresh', lambda: terrain(8, 8, 3), 'goal and random mud cells (-5 to enter)'),
    ('randsa30', 'fresh', lambda: random_sa(30, 5, 21), 'random, reward per state-action'),
    ('randsa45', 'fresh', lambda: random_sa(45, 8, 22), 'random, reward per state-action'),
    ('rooms13', 'fresh', lambda: rooms(13, goal=(11, 2)), 'four rooms 13, goal in the SW room'),
    ('obst12', 'fresh', lambda: obstacles(12, 12, 0.2, 9), 'random walls 20 %, 12x12'),
    ('slip7', 'fresh', lambda: grid(7, 7, goals=[(3, 3)], slip=0.2), 'slippery grid 0.2, goal centre'),
    ('cliff10x5', 'fresh', lambda: cliff(10, 5), 'cliff walking 10x5'),
    ('taxi4w', 'fresh', lambda: taxi(4, [(0, 0), (0, 3), (3, 0), (3, 3)], walls_v=[((0, 1), (0, 2)), ((3, 1), (3, 2))]),
     'taxi 4x4 with two walls'),
    ('exits9s', 'fresh', lambda: grid(9, 9, goals=[(0, 8)], holes=[(8, 0)], hole_r=0.5, slip=0.1),
     'two exits (1 and 0.5), slip 0.1'),
    ('mud10', 'fresh', lambda: terrain(10, 10, 7, mud=0.25, cost=2.0), 'goal and mud cells (-3 to enter)'),
    ('rand40g', 'fresh', lambda: random_mdp(40, 6, 31), 'random, goal reward'),
    ('rand60g', 'fresh', lambda: random_mdp(60, 10, 32), 'random, goal reward'),
    ('rand55u', 'fresh', lambda: random_mdp(55, 7, 33, reward='uniform'), 'random, uniform rewards'),
]
QUICK = ['grid6', 'lake4', 'rand30', 'grid9x6cost', 'cliff12x4', 'lake8', 'rand25']
FRACS = (0.1, 0.2, 0.4)
CLI = ('default', 'paper', 'old')     # methods run through the CLI
PY = ('majority', 'nearest', 'const*')  # computed here (const*: oracle)

# --------------------------------------------------------------------------


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def hops_matrix(P):
    """All-pairs hop counts in the undirected support graph (inf: unreachable)."""
    n = P.shape[0]
    A = (P > 0).any(1)
    A = A | A.T
    np.fill_diagonal(A, False)
    nb = [np.nonzero(A[x])[0] for x in range(n)]
    H = np.full((n, n), np.inf)
    for s in range(n):
        H[s, s] = 0
        q = deque([s])
        while q:
            u = q.popleft()
            for v in nb[u]:
                if H[s, v] == np.inf:
                    H[s, v] = H[s, u] + 1
                    q.append(v)
    return H


def run(cmd, timeout=None):
    t = time.time()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=timeout)
    return p, time.time() - t


def compile_metric(binary, model, out, extra=(), timeout=None):
    p, dt = run([binary, 'compile', model, '-o', out, '--threads', '1'] + list(extra), timeout)
    if p.returncode:
        raise RuntimeError('%s compile failed (%d): %s' % (binary, p.returncode,
                                                            p.stderr.decode(errors='replace')))
    return p.stderr.decode(errors='replace'), dt


def classify(binary, metric, demo, n, m):
    p, _ = run([binary, 'classify', metric, demo])
    if p.returncode:
        raise RuntimeError('classify failed (%d): %s' % (p.returncode, p.stderr.decode(errors='replace')))
    lines = p.stdout.decode().splitlines()
    assert lines[0].split('\t')[:2] == ['state', 'action'], lines[0]
    pol = np.full(n, -1)
    for ln in lines[1:]:
        f = ln.split('\t')
        assert len(f) == 2 + m, ln
        pol[int(f[0])] = -1 if f[1] == '?' else int(f[1])
    assert len(lines) == n + 1
    return pol, p.stderr.decode(errors='replace')


def majority(demo, m):
    return int(np.argmax(np.bincount([a for _, a in demo], minlength=m)))  # ties: lowest


def nearest(H, demo, n, m):
    xs = np.array([x for x, _ in demo])
    ac = np.array([a for _, a in demo])
    pol = np.empty(n, int)
    for x in range(n):
        d = H[x, xs]
        near = d == d.min()   # all inf -> every demonstrated state
        pol[x] = int(np.argmax(np.bincount(ac[near], minlength=m)))
    return pol


def accuracy(pol, opt, us):
    return 100.0 * np.mean([pol[x] >= 0 and opt[x, pol[x]] for x in us])


def kernel_of(stderr):
    # "mdpm compile: default learner: the hops kernel (simulated accuracy over
    # 24 goal tasks: hops 0.822, pairs 0.695; 0.01 s)"
    m = re.search(r'default learner: the (\w+) kernel .*hops ([0-9.]+), pairs ([0-9.]+)', stderr)
    return (m.group(1), '%s / %s' % (m.group(2), m.group(3))) if m else ('-', '')


def sigma_of(stderr):
    # "mdpm classify: learner = hops kernel (...), sigma 1 hops, ..."
    for ln in stderr.splitlines():
        if 'sigma ' in ln:
            t = ln.split('sigma ', 1)[1].split()[0].rstrip(',')
            return t
    return '?'


def study_world(name, kind, build, a, tmp):
    w = build()
    n, m = w['P'].shape[:2]
    opt = optimal_sets(w)
    nonterm = np.nonzero(~w['terminal'])[0]
    H = hops_matrix(w['P'])
    model = os.path.join(tmp, name + '.mdp')
    write_cassandra(w, model)
    info = dict(name=name, kind=kind, n=n, m=m, L=len(nonterm))
    if n > a.max_states:
        info['skip'] = '%d states > --max-states %d' % (n, a.max_states)
        return info, None
    bins = {'default': (a.mdpm, []), 'paper': (a.mdpm, ['--learner', 'paper'])}
    if a.old:
        bins['old'] = (a.old, [])
    metrics, ctime = {}, {}
    for meth, (b, extra) in bins.items():
        out = os.path.join(tmp, '%s.%s.mdpm' % (name, meth))
        try:
            err, dt = compile_metric(b, model, out, extra, timeout=a.compile_timeout)
        except subprocess.TimeoutExpired:
            info['skip'] = '%s compile took more than %d s' % (meth, a.compile_timeout)
            return info, None
        metrics[meth] = out
        ctime[meth] = dt
        if meth == 'default':
            info['kernel'], info['ksc'] = kernel_of(err)
        log('  %-12s %-7s compiled in %.1f s %s' % (name, meth, dt,
                                                    err.strip().splitlines()[-1] if err.strip() else ''))
    info['ctime'] = ctime
    info['same'] = 'old' in metrics and filecmp.cmp(metrics['old'], metrics['paper'], shallow=False)
    res = {meth: {f: [] for f in FRACS} for meth in list(bins) + list(PY)}
    sig = {f: {} for f in FRACS}
    demo_path = os.path.join(tmp, name + '.demo')
    seed = zlib.crc32(name.encode())
    for fi, frac in enumerate(FRACS):
        k = max(1, int(round(frac * len(nonterm))))
        for t in range(a.trials):
            rng = np.random.default_rng([a.seed, seed, fi, t])
            xs = rng.choice(nonterm, k, replace=False)
            demo = [(int(x), int(rng.choice(np.nonzero(opt[x])[0]))) for x in xs]
            with open(demo_path, 'w') as f:
                f.write('# %s, %d of %d non-terminal states, trial %d\n' % (name, k, len(nonterm), t))
                for x, b in demo:
                    f.write('%d %d\n' % (x, b))
            dem = set(xs.tolist())
            us = [x for x in nonterm if x not in dem]
            if not us:
                continue
            for meth, (b, _) in bins.items():
                pol, err = classify(b, metrics[meth], demo_path, n, m)
                res[meth][frac].append(accuracy(pol, opt, us))
                if meth == 'default':
                    s = 'goals' if 'learner = goals' in err else sigma_of(err)
                    sig[frac][s] = sig[frac].get(s, 0) + 1
            res['majority'][frac].append(accuracy(np.full(n, majority(demo, m)), opt, us))
            res['nearest'][frac].append(accuracy(nearest(H, demo, n, m), opt, us))
            res['const*'][frac].append(max(accuracy(np.full(n, b), opt, us) for b in range(m)))
    info['sigma'] = sig
    return info, res


def mean(v):
    return float(np.mean(v)) if len(v) else float('nan')


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument('--trials', type=int, default=10)
    ap.add_argument('--quick', action='store_true', help='3 trials, a subset of the worlds')
    ap.add_argument('--mdpm', default=os.path.join(here, '..', 'build', 'tools', 'mdpm'),
                    help='the mdpm under test (default: ../build/tools/mdpm); copied at the start')
    ap.add_argument('--old', default='/work/wt-old/build/tools/mdpm',
                    help="the old default's mdpm (built from 9e38884), or 'none'")
    ap.add_argument('--worlds', help='comma-separated subset')
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--max-states', type=int, default=400)
    ap.add_argument('--compile-timeout', type=int, default=120, help='seconds; a world over it is skipped')
    ap.add_argument('--keep', help='write the models, metrics and demos here instead of a temp dir')
    a = ap.parse_args()
    if a.quick:
        a.trials = 3
    a.mdpm = os.path.abspath(a.mdpm)
    if a.old in ('none', '') or not os.access(a.old, os.X_OK):
        if a.old not in ('none', ''):
            log('old default %s not found: column left out' % a.old)
        a.old = None
    sel = [w for w in WORLDS if (not a.quick or w[0] in QUICK)]
    if a.worlds:
        want = a.worlds.split(',')
        bad = set(want) - {w[0] for w in WORLDS}
        if bad:
            ap.error('unknown worlds: %s' % ', '.join(sorted(bad)))
        sel = [w for w in WORLDS if w[0] in want]

    t0 = time.time()
    rows = []
    with tempfile.TemporaryDirectory(prefix='learn_study.') as td:
        tmp = a.keep or td
        os.makedirs(tmp, exist_ok=True)
        # run copies: a rebuild of the build directory during the study
        # (others share it) then neither breaks it nor mixes two versions
        ident = {}
        for attr in ('mdpm', 'old'):
            src = getattr(a, attr)
            if src:
                dst = os.path.join(tmp, 'bin-%s' % attr)
                shutil.copy2(src, dst)
                setattr(a, attr, dst)
                with open(dst, 'rb') as f:
                    sha = hashlib.sha256(f.read()).hexdigest()[:12]
                ver = run([dst, '--version'])[0].stdout.decode(errors='replace').strip()
                ident[attr] = '`%s` (%s, sha256 %s)' % (src, ver, sha)
        for name, kind, build, note in sel:
            tw = time.time()
            info, res = study_world(name, kind, build, a, tmp)
            info['note'] = note
            rows.append((info, res))
            if res is None:
                log('%-12s skipped: %s' % (name, info['skip']))
            else:
                log('%-12s %s  %.0f s  ' % (name, kind, time.time() - tw) +
                    '  '.join('%s %.1f' % (k, mean(sum(v.values(), []))) for k, v in res.items()))
    elapsed = time.time() - t0

    meths = list(CLI if a.old else CLI[:2]) + list(PY)
    out = []
    p = out.append
    p('# Default learner study (experiments/learn_study.py)')
    p('')
    p('mdpm: %s; old default: %s; %d trials per world and fraction; demonstrations of %s of the '
      'non-terminal states (at least 1); accuracy (%%) on the undemonstrated non-terminal states '
      '(`?` = wrong); %.0f s in all.' % (ident['mdpm'], ident.get('old', 'not run'), a.trials,
                                          '/'.join('%d %%' % round(100 * f) for f in FRACS), elapsed))
    p('')
    p('default = `mdpm compile M` + `mdpm classify` (the stored kernel or the goal member); paper = `mdpm compile '
      '--learner paper` + `mdpm classify` (Eqs. 5-6, --sigma auto); old = both from 9e38884; '
      'majority = most frequent demonstrated action; nearest = label of the nearest demonstrated state '
      'in hops (majority among equidistant); const* = best constant action chosen with the answers '
      '(an oracle, context only). kernel = what `mdpm compile` chose (its simulated accuracy hops/pairs).')
    p('')
    p('goals = the share of demonstrations on which `mdpm classify` chose the goal member (format 1.3, '
      'docs/runtime.md) over that kernel.')
    p('')
    p('| world | kind | n×m | kernel (sim. hops / pairs) | goals | ' + ' | '.join(meths) + ' |')
    p('|---|---|---|---|---:|' + '---:|' * len(meths))
    for info, res in rows:
        head = '| %s | %s | %d×%d | ' % (info['name'], info['kind'], info['n'], info['m'])
        if res is None:
            p(head + 'skipped: %s |' % info['skip'] + ' |' * (len(meths) + 1))
            continue
        ng = sum(info['sigma'][f].get('goals', 0) for f in FRACS)
        nt = sum(sum(info['sigma'][f].values()) for f in FRACS)
        p(head + '%s (%s) | %.0f %% | ' % (info['kernel'], info['ksc'], 100.0 * ng / max(1, nt)) +
          ' | '.join('%.1f' % mean(sum(res[k].values(), [])) for k in meths) + ' |')
    p('')
    p('## Per fraction')
    p('')
    p('| world | frac | k | default σ (count) | ' + ' | '.join(meths) + ' |')
    p('|---|---:|---:|---|' + '---:|' * len(meths))
    for info, res in rows:
        if res is None:
            continue
        for f in FRACS:
            k = max(1, int(round(f * info['L'])))
            sg = ', '.join('%s (%d)' % kv for kv in sorted(info['sigma'][f].items()))
            p('| %s | %d %% | %d | %s | ' % (info['name'], round(100 * f), k, sg) +
              ' | '.join('%.1f' % mean(res[m][f]) for m in meths) + ' |')
    p('')
    p('## Summary')
    p('')
    for kind in ('tuning', 'held-out', 'fresh'):
        gaps, losses = [], []
        for info, res in rows:
            if res is None or info['kind'] != kind:
                continue
            mm = {k: mean(sum(res[k].values(), [])) for k in meths}
            rivals = [r for r in ('majority', 'nearest', 'old') if r in mm]
            best = max(rivals, key=lambda r: mm[r])
            gaps.append(mm['default'] - mm[best])
            if mm['default'] < mm[best] - 2:
                losses.append('%s (%.1f vs %s %.1f)' % (info['name'], mm['default'], best, mm[best]))
        if gaps:
            p('- %s worlds (%d): mean of default − best of {%s} = %+.1f points; default < best − 2 in '
              '%d world%s%s' % (kind, len(gaps), ', '.join(rivals), float(np.mean(gaps)), len(losses),
                               '' if len(losses) == 1 else 's', ': ' + ', '.join(losses) if losses else ''))
    done = [info for info, res in rows if res is not None]
    if a.old and done:
        p('- the old and the `--learner paper` metric files are byte-identical in %d of %d worlds (where '
          'they are, old and paper differ only through `mdpm classify`)' % (sum(i['same'] for i in done),
                                                                            len(done)))
    skipped = [info for info, res in rows if res is None]
    for info in skipped:
        p('- %s skipped: %s' % (info['name'], info['skip']))
    ct = [(info['name'], info['ctime']) for info, res in rows if res is not None]
    p('- compile times (s, --threads 1): ' + ', '.join(
        '%s %s' % (nm, '/'.join('%.1f' % c[k] for k in c)) for nm, c in ct) + ' (' + '/'.join(
        ct[0][1]) + ')' if ct else '')
    print('\n'.join(out))


if __name__ == '__main__':
    main()
