# SPDX-License-Identifier: MIT
"""A notebook-style walk-through of mdpm from Python, as a plain script.

    PYTHONPATH=build/python python3 examples/walkthrough.py [OUT.png]

1. a grid world built from numpy arrays (no file),
2. its lax-bisimulation metric (mdpm.compile),
3. a policy generalized from a few demonstrated states (Metric.classify),
4. active learning: ask for the state the metric is least sure of
   (Metric.query), label it with an optimal action, repeat -- against
   asking at random,
5. a plot of both learning curves and of the learned policy (matplotlib,
   Agg backend: no display needed), saved to OUT.png (default: a
   temporary file, whose name is printed).

Every number printed comes from the library; the test suite runs this
script (tests/python/test_walkthrough.py) and checks what it prints.
"""
import os
import sys
import tempfile

import numpy as np

import matplotlib
matplotlib.use("Agg")  # before pyplot: render to files only
import matplotlib.pyplot as plt  # noqa: E402

import mdpm  # noqa: E402

# ---------------------------------------------------------------- 1. model
# A W x H grid, actions up/down/left/right; the intended move with
# probability 1 - SLIP, each perpendicular one with SLIP / 2; walls stay.
# Reaching the goal (top right) pays 1 and the goal is absorbing.
W, H, SLIP, GAMMA = 6, 5, 0.1, 0.9
ACTIONS = ["up", "down", "left", "right"]
MOVES = {"up": (0, -1), "down": (0, 1), "left": (-1, 0), "right": (1, 0)}
SIDE = {"up": ("left", "right"), "down": ("left", "right"), "left": ("up", "down"),
        "right": ("up", "down")}
n, m = W * H, len(ACTIONS)
goal = W - 1  # (x, y) = (W-1, 0)


def step(s, a):
    x, y = s % W, s // W
    dx, dy = MOVES[a]
    nx, ny = x + dx, y + dy
    return ny * W + nx if 0 <= nx < W and 0 <= ny < H else s


P = np.zeros((n, m, n))
R = np.zeros((n, m))
for s in range(n):
    for i, a in enumerate(ACTIONS):
        if s == goal:
            P[s, i, s] = 1.0
            continue
        for b, p in ((a, 1 - SLIP), (SIDE[a][0], SLIP / 2), (SIDE[a][1], SLIP / 2)):
            P[s, i, step(s, b)] += p
        R[s, i] = P[s, i, goal]  # expected reward of arriving at the goal

states = [f"x{s % W}y{s // W}" for s in range(n)]
model = mdpm.Model(P, R, states=states, actions=ACTIONS, discount=GAMMA)
print(f"model: {model.n_states} states, {model.n_actions} actions")

# --------------------------------------------------------------- 2. metric
met = mdpm.compile(model, gamma=GAMMA)
print(f"metric: {met.info['iterations']} iterations, bound {met.info['bound']:.2g}, "
      f"{met.info['bytes']} bytes")

# ------------------------------------------------ 3. learn from a few states
truth = mdpm.solve(model, details=True)
teacher = truth.Q.argmax(axis=1)  # an optimal action per state
demo = [(s, int(teacher[s])) for s in (0, n - 1, n // 2)]
policy = met.policy(demo)
print(f"3 demonstrated states: {mdpm.score(model, policy, demo=demo)['undemonstrated']:.3f} of the "
      "others correct")

# ----------------------------------------------------- 4. active learning


def learning_curve(strategy, steps):
    shown = [demo[0]]
    curve = []
    for _ in range(steps):
        curve.append(mdpm.score(model, met.policy(shown))["all"])
        x = met.query(shown, strategy=strategy, seed=len(shown))
        shown.append((x, int(teacher[x])))
    return curve, shown


STEPS = 12
active, shown = learning_curve(None, STEPS)      # the library's default (eer)
passive, _ = learning_curve("random", STEPS)
print("accuracy, eer:    " + " ".join(f"{v:.2f}" for v in active))
print("accuracy, random: " + " ".join(f"{v:.2f}" for v in passive))

# --------------------------------------------------------------- 5. plots
out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(tempfile.mkdtemp(), "walkthrough.png")
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
k = np.arange(1, STEPS + 1)
ax1.plot(k, active, "o-", label="query (eer)")
ax1.plot(k, passive, "s--", label="random states")
ax1.set_xlabel("demonstrated states")
ax1.set_ylabel("states with an optimal action")
ax1.set_ylim(0, 1.05)
ax1.legend()
ax1.set_title("learning curve")

final = met.policy(shown)
arrows = {0: (0, 0.35), 1: (0, -0.35), 2: (-0.35, 0), 3: (0.35, 0)}
for s in range(n):
    x, y = s % W, H - 1 - s // W
    if s == goal:
        ax2.text(x, y, "G", ha="center", va="center", fontsize=14)
    elif final[s] >= 0:
        dx, dy = arrows[int(final[s])]
        ok = truth.optimal[s, final[s]]
        ax2.arrow(x - dx / 2, y - dy / 2, dx, dy, head_width=0.15, length_includes_head=True,
                  color="tab:green" if ok else "tab:red")
    else:
        ax2.text(x, y, "?", ha="center", va="center")
for s, _a in shown:
    ax2.add_patch(plt.Circle((s % W, H - 1 - s // W), 0.42, fill=False, color="tab:blue"))
ax2.set_xlim(-0.5, W - 0.5)
ax2.set_ylim(-0.5, H - 0.5)
ax2.set_aspect("equal")
ax2.set_xticks([])
ax2.set_yticks([])
ax2.set_title("learned policy (circles: demonstrated)")
fig.tight_layout()
fig.savefig(out, dpi=80)
print(f"plot: {out}")
