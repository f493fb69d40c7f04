#!/bin/sh
# SPDX-License-Identifier: MIT
# bench-pi.sh -- policy iteration against the default solver (scripts/bench.sh
# --pi; docs/performance.md, "Policy iteration").  Usage: [--long] [--pairs K]
set -eu
cd "$(dirname "$0")/.."
LONG=0 PAIRS=3
while [ $# -gt 0 ]; do
    case "$1" in
    --long) LONG=1 ;;
    --pairs) PAIRS="$2"; shift ;;
    *) echo "usage: scripts/bench.sh --pi [--long] [--pairs K]" >&2; exit 2 ;;
    esac
    shift
done
[ -d build ] || meson setup build -Dtests=false >/dev/null
meson compile -C build >/dev/null
M=build/tools/mdpm
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT INT TERM
mkdir -p docs/results
OUT=docs/results/bench-pi.tsv

# A Markov chain: one action, each state reaching 4 to 6 random states.
chain() { $M gen random --states "$1" --actions 1 --branch "$(echo "4 $1" | awk '{print $1/$2}'):$(echo "6 $1" | awk '{print $1/$2}')" --seed 1 -o "$2"; }

# one compile: prints "wall_s peak_kib iterations bound cpu_s" (CPU seconds,
# user + system over both threads: on a shared machine the steadier measure)
one() { # model solver gamma
    /usr/bin/time -f "%e %M %U %S" -o "$T/time" $M compile "$1" --solver "$2" --gamma "$3" --max-iter 100000 -q -o "$T/out.mdpm"
    it=$($M inspect "$T/out.mdpm" --json | sed 's/.*"iterations":\([0-9]*\).*/\1/')
    bd=$($M inspect "$T/out.mdpm" --json | sed 's/.*"bound":\([^,]*\),.*/\1/')
    set -- $(cat "$T/time")
    echo "$1 $2 $it $bd $(echo "$3 $4" | awk '{print $1 + $2}')"
}

median() { sort -g | awk '{a[NR]=$1} END{print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }

# pairs of runs (pi, then fast) on one model; one row per solver
bench() { # name model gamma pairs [pi-only]
    : >"$T/pi" && : >"$T/fast" && : >"$T/ratio"
    k=0
    while [ $k -lt "$4" ]; do
        one "$2" pi "$3" >>"$T/pi"
        if [ -z "${5:-}" ]; then
            one "$2" fast "$3" >>"$T/fast"
            echo "$(tail -1 "$T/fast" | cut -d' ' -f5) $(tail -1 "$T/pi" | cut -d' ' -f5)" | awk '{print $1/$2}' >>"$T/ratio"
        fi
        k=$((k + 1))
    done
    for s in pi fast; do
        [ -s "$T/$s" ] || continue
        t=$(cut -d' ' -f1 "$T/$s" | median)
        cpu=$(cut -d' ' -f5 "$T/$s" | median)
        mem=$(cut -d' ' -f2 "$T/$s" | median)
        printf '%s\t%s\t%s\t%s\t%s\t%s\t%.1f\t%s\t%s\n' "$1" "$3" "$s" "$(tail -1 "$T/$s" | cut -d' ' -f3)" \
            "$t" "$cpu" "$(echo "$mem" | awk '{print $1/1024}')" "$(tail -1 "$T/$s" | cut -d' ' -f4)" \
            "$([ $s = fast ] && [ -s "$T/ratio" ] && median <"$T/ratio" || echo -)" | tee -a "$OUT"
    done
}

printf 'model\tgamma\tsolver\titerations\twall s (median)\tCPU s (median)\tpeak RSS MiB\tbound\tfast/pi CPU (median of paired ratios)\n' | tee "$OUT"
chain 1000 "$T/c1k.mdp"
bench chain-1000 "$T/c1k.mdp" 0.9 "$PAIRS"
bench chain-1000 "$T/c1k.mdp" 0.99 1
chain 3000 "$T/c3k.mdp"
bench chain-3000 "$T/c3k.mdp" 0.9 1
bench chain-3000 "$T/c3k.mdp" 0.99 1 pi-only
$M gen random --states 30 --actions 5 --branch 0.2:0.4 --seed 1 -o "$T/r30.mdp"
bench random-30x5 "$T/r30.mdp" 0.99 "$PAIRS"
$M gen clusters -o "$T/cl.mdp"
bench clusters-72x5 "$T/cl.mdp" 0.99 "$PAIRS"
$M gen grid --width 20 --height 20 --slip 0 -o "$T/grid.mdp"
bench grid-400x4 "$T/grid.mdp" 0.99 1
$M gen random --states 50 --actions 10 --branch 0.2:0.4 --seed 2 -o "$T/r50.mdp"
bench random-50x10 "$T/r50.mdp" 0.99 1
if [ $LONG = 1 ]; then
    chain 10000 "$T/c10k.mdp"
    bench chain-10000 "$T/c10k.mdp" 0.9 1 pi-only
fi
echo "wrote $OUT"
