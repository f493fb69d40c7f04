#!/bin/sh
# SPDX-License-Identifier: MIT
# bench-auto.sh -- the default command against the one before --solver auto
# (scripts/bench.sh --auto; docs/performance.md, "The default solver").
# Usage: [--quick] [--pairs K] [--mdpm PATH]
#
# `mdpm compile MODEL -o OUT` with no flags at all (today's default,
# --solver auto, with the default learner) against the same command with
# --solver fast (the default before auto), in K pairs of runs (default 3)
# whose order alternates, on one machine in one run: medians of wall and
# CPU seconds, and the median of the pairs' own fast/default ratios (this
# machine's speed moves from one minute to the next; a pair sees one
# speed).  Each default file is also compared with the file of the solver
# auto picked (cmp: pi's when it picked pi, --solver fast's otherwise).
# The first model is the target: a 2000-state Markov chain (one action,
# 4-6 successors a state) at least 3x faster by default.  --quick leaves it
# out (the 300-state chain stays).  Writes docs/results/bench-auto.tsv.
set -eu
cd "$(dirname "$0")/.."
PAIRS=3 QUICK=0 M=build/tools/mdpm
while [ $# -gt 0 ]; do
    case "$1" in
    --quick) QUICK=1 ;;
    --pairs) PAIRS="$2"; shift ;;
    --mdpm) M="$2"; shift ;;
    *) echo "usage: scripts/bench.sh --auto [--quick] [--pairs K] [--mdpm PATH]" >&2; exit 2 ;;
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
OUT=docs/results/bench-auto.tsv

# one compile: "wall_s cpu_s" (CPU: user + system over all threads)
one() { # model out [flags]
    model=$1 out=$2
    shift 2
    /usr/bin/time -f "%e %U %S" -o "$T/time" "$M" compile "$model" -o "$out" -q "$@"
    awk '{print $1, $2 + $3}' "$T/time"
}

median() { sort -g | awk '{a[NR]=$1} END{print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }

bench() { # name model
    : >"$T/def" && : >"$T/fast" && : >"$T/rw" && : >"$T/rc"
    k=0
    while [ $k -lt "$PAIRS" ]; do
        if [ $((k % 2)) -eq 0 ]; then
            d=$(one "$2" "$T/def.mdpm") && f=$(one "$2" "$T/fast.mdpm" --solver fast)
        else
            f=$(one "$2" "$T/fast.mdpm" --solver fast) && d=$(one "$2" "$T/def.mdpm")
        fi
        echo "$d" >>"$T/def" && echo "$f" >>"$T/fast"
        echo "$f $d" | awk '{print ($3 > 0 ? sprintf("%.2f", $1 / $3) : "-")}' >>"$T/rw"
        echo "$f $d" | awk '{print ($4 > 0 ? sprintf("%.2f", $2 / $4) : "-")}' >>"$T/rc"
        k=$((k + 1))
    done
    if "$M" inspect "$T/def.mdpm" --json | grep -q '"solver":"pi"'; then
        pick=pi
        "$M" compile "$2" -o "$T/pick.mdpm" -q --solver pi
    else
        pick=fast
        cp "$T/fast.mdpm" "$T/pick.mdpm"
    fi
    same=$(cmp -s "$T/def.mdpm" "$T/pick.mdpm" && echo "identical to --solver $pick" || echo "DIFFERS from --solver $pick")
    printf '%s\t%s\t%.3f\t%.3f\t%.3f\t%.3f\t%s\t%s\t%s\t%s\n' "$1" "$pick" \
        "$(cut -d' ' -f1 "$T/def" | median)" "$(cut -d' ' -f2 "$T/def" | median)" \
        "$(cut -d' ' -f1 "$T/fast" | median)" "$(cut -d' ' -f2 "$T/fast" | median)" \
        "$(median <"$T/rw")" "$(median <"$T/rc")" "$PAIRS" "$same" | tee -a "$OUT"
}

printf 'model\tauto picks\tdefault wall s\tdefault CPU s\t--solver fast wall s\t--solver fast CPU s\tfast/default wall (median of pairs)\tfast/default CPU\tpairs\tfile\n' | tee "$OUT"
# Markov chains: one action, each state reaching 4 to 6 random states
# (the chains of scripts/bench.sh --pi)
chain() { "$M" gen random --states "$1" --actions 1 --branch "$(echo "4 $1" | awk '{print $1/$2}'):$(echo "6 $1" | awk '{print $1/$2}')" --seed 1 -o "$2"; }
if [ $QUICK = 0 ]; then
    chain 2000 "$T/c2k.mdp"
    bench chain-2000 "$T/c2k.mdp"
fi
chain 300 "$T/c300.mdp"
bench chain-300 "$T/c300.mdp"
# a chain whose rows reach 1 or 2 states: every LP a closed form, fast kept
"$M" gen random --states 300 --actions 1 --branch 0.0034:0.0067 --seed 1 -o "$T/c300n.mdp"
bench chain-300-narrow "$T/c300n.mdp"
# several actions: fast kept, the file byte for byte
bench grid8 examples/grid8.mdp
"$M" gen clusters -o "$T/cl.mdp"
bench clusters-72x5 "$T/cl.mdp"
"$M" gen random --states 30 --actions 5 --branch 0.2:0.4 --seed 1 -o "$T/r30.mdp"
bench random-30x5 "$T/r30.mdp"
echo "wrote $OUT"
