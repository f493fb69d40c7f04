#!/bin/sh
# SPDX-License-Identifier: MIT
# bench-auto-rule.sh -- the measurements behind --solver auto's rule
# (scripts/bench.sh --auto-rule; docs/performance.md, "The default solver").
# Usage: [--pairs K] [--quick] [--mdpm PATH]
#
# For each model and flags: K pairs (default 3) of compiles, --solver fast
# and --solver pi, their order alternating (--learner paper -q: the solver
# alone), and per row the iterations (passes for pi), the median CPU
# seconds (user + system: on a shared machine steadier than wall time) and
# the median of the pairs' own fast/pi CPU ratios; "auto" is the solver
# --solver auto picks (a default compile, compared byte for byte with that
# solver's file).  Every condition of the rule is crossed: one action or
# several, rows of 1-2 states or more, rows up to 16 or more, value
# iteration's count to the tolerance (gamma, --tol) below or above 100.
# Times are /usr/bin/time's, to 0.01 s: the smallest models' ratios are
# "-".  --quick: the 300-state models at gamma 0.9 and 0.99 only.  About
# 17 minutes on the shared 2-core machine (2026-12-24; 8 with --quick);
# writes docs/results/bench-auto-rule.tsv.
set -eu
cd "$(dirname "$0")/.."
PAIRS=3 QUICK=0 M=build/tools/mdpm
while [ $# -gt 0 ]; do
    case "$1" in
    --pairs) PAIRS="$2"; shift ;;
    --quick) QUICK=1 ;;
    --mdpm) M="$2"; shift ;;
    *) echo "usage: scripts/bench.sh --auto-rule [--pairs K] [--quick] [--mdpm PATH]" >&2; exit 2 ;;
    esac
    shift
done
if [ "$M" = build/tools/mdpm ]; then
    [ -d build ] || meson setup build -Dtests=disabled >/dev/null
    meson compile -C build >/dev/null
fi
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT INT TERM
mkdir -p docs/results
OUT=docs/results/bench-auto-rule.tsv

one() { # model out [flags]: "cpu_s iterations"
    model=$1 out=$2
    shift 2
    /usr/bin/time -f "%U %S" -o "$T/time" "$M" compile "$model" -o "$out" -q --learner paper "$@" 2>/dev/null
    echo "$(awk '{print $1 + $2}' "$T/time") $("$M" inspect "$out" --json | sed 's/.*"iterations":\([0-9]*\).*/\1/')"
}

median() { sort -g | awk '{a[NR]=$1} END{print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }

row() { # name model [flags]
    name=$1 model=$2
    shift 2
    : >"$T/f" && : >"$T/p" && : >"$T/r"
    k=0
    while [ $k -lt "$PAIRS" ]; do
        if [ $((k % 2)) -eq 0 ]; then
            f=$(one "$model" "$T/f.mdpm" --solver fast "$@") && p=$(one "$model" "$T/p.mdpm" --solver pi "$@")
        else
            p=$(one "$model" "$T/p.mdpm" --solver pi "$@") && f=$(one "$model" "$T/f.mdpm" --solver fast "$@")
        fi
        echo "$f" >>"$T/f" && echo "$p" >>"$T/p"
        echo "$f $p" | awk '{print ($3 > 0 ? sprintf("%.2f", $1 / $3) : "-")}' >>"$T/r"
        k=$((k + 1))
    done
    "$M" compile "$model" -o "$T/a.mdpm" -q --learner paper "$@" 2>/dev/null
    if cmp -s "$T/a.mdpm" "$T/p.mdpm"; then pick=pi; elif cmp -s "$T/a.mdpm" "$T/f.mdpm"; then pick=fast; else pick=NEITHER; fi
    printf '%s\t%s\t%s\t%s\t%s\t%.3f\t%.3f\t%s\n' "$name" "${*:-}" "$pick" "$(tail -1 "$T/f" | cut -d' ' -f2)" \
        "$(tail -1 "$T/p" | cut -d' ' -f2)" "$(cut -d' ' -f1 "$T/f" | median)" "$(cut -d' ' -f1 "$T/p" | median)" \
        "$(median <"$T/r")" | tee -a "$OUT"
}

# mdpm gen random with exactly k successors per row (k/n of n states), or LO..HI
gen() { # n actions kLO kHI seed out
    "$M" gen random --states "$1" --actions "$2" --branch "$(echo "$3 $1" | awk '{print $1/$2}'):$(echo "$4 $1" | awk '{print $1/$2}')" --seed "$5" -o "$6"
}
# Chains: a share S of the rows with 4-6 random states and the rest with
# REST (1 or 2) (mix); each state one random successor (det); a walk on a
# line, x to x-1, x, x+1 (bd: a birth-death chain).
chain() { # kind n share rest out
    /usr/bin/python3 - "$@" <<'PY'
import random, sys
kind, n, s, rest, out = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
rng = random.Random(2)
wide = set(rng.sample(range(n), round(s * n)))
with open(out, "w") as f:
    f.write("values: reward\nstates: %d\nactions: 1\n" % n)
    for x in range(n):
        if kind == "mix":
            succ = rng.sample(range(n), rng.randint(4, 6) if x in wide else rest)
            w = [0.05 + rng.random() for _ in succ]
        elif kind == "det":
            succ, w = [rng.randrange(n)], [1]
        else:
            succ = sorted({max(0, x - 1), x, min(n - 1, x + 1)})
            w = [1 + (x * 7 + j * 3) % 5 for j in range(len(succ))]
        for y, wy in zip(succ, w):
            f.write("T: 0 : %d : %d %.17g\n" % (x, y, wy / sum(w)))
PY
}

printf 'model\tflags\tauto picks\tfast iterations\tpi passes\tfast CPU s\tpi CPU s\tfast/pi CPU (median of pairs)\n' | tee "$OUT"
gen 300 1 4 6 1 "$T/c300.mdp"
gen 300 1 2 2 1 "$T/c300k2.mdp"
gen 300 1 3 3 1 "$T/c300k3.mdp"
gen 300 1 16 16 1 "$T/c300k16.mdp"
gen 300 1 24 24 1 "$T/c300k24.mdp"
gen 300 2 4 6 1 "$T/a2n300.mdp"
gen 300 2 1 2 1 "$T/a2n300n.mdp"
"$M" gen clusters -o "$T/cl.mdp"
"$M" gen grid --width 8 --height 8 --slip 0.1 -o "$T/g8.mdp"
chain mix 300 0.25 2 "$T/mix25.mdp"
chain mix 300 0.5 2 "$T/mix50.mdp"
chain det 300 0 0 "$T/det300.mdp"
chain bd 300 0 0 "$T/bd300.mdp"
for g in 0.9 0.99; do
    for m in c300 c300k2 c300k3 c300k16 mix25 mix50 det300 bd300 a2n300 a2n300n cl g8; do
        row "$m" "$T/$m.mdp" --gamma $g
    done
done
[ $QUICK = 1 ] && { echo "wrote $OUT"; exit 0; }
row c300k24 "$T/c300k24.mdp" --gamma 0.9
for g in 0.5 0.7 0.8 0.85; do row c300 "$T/c300.mdp" --gamma $g; done
for t in 1e-2 1e-3 1e-4; do row c300 "$T/c300.mdp" --gamma 0.9 --tol $t; done
gen 1000 1 4 6 1 "$T/c1000.mdp"
gen 1000 1 2 2 1 "$T/c1000k2.mdp"
gen 100 1 4 6 1 "$T/c100.mdp"
gen 20 1 4 6 1 "$T/c20.mdp"
for m in c1000 c1000k2 c100 c20; do row "$m" "$T/$m.mdp" --gamma 0.9; done
gen 200 1 40 80 1 "$T/c200d.mdp"
row c200-dense "$T/c200d.mdp" --gamma 0.9
for m in fig1 grid grid8; do row "$m" "examples/$m.mdp"; done
echo "wrote $OUT"
