#!/bin/sh
# SPDX-License-Identifier: MIT
# bench.sh -- run the compiler benchmark suite and plot it (docs/performance.md).
# Usage: scripts/bench.sh [--quick] [--budget SECONDS] [--verify]
#        scripts/bench.sh --pi [--long] [--pairs K]
#        scripts/bench.sh --auto [--quick] [--pairs K] [--mdpm PATH]
#        scripts/bench.sh --auto-rule [--quick] [--pairs K] [--mdpm PATH]
# Writes the table to docs/results/bench.tsv and the plot to
# docs/results/bench-time.png (gnuplot).  Takes ~6 minutes without --quick.
# --pi: policy iteration (--solver pi) against the default solver on Markov
# chains of 1000 and 3000 states (--long: and 10,000, pi only) at gamma 0.9
# and 0.99, and on the benchmark models at gamma 0.99; runs in pairs (pi,
# then fast), K pairs (default 3) on what takes under a minute, medians;
# docs/results/bench-pi.tsv.  About 6 minutes on a quiet 2-core machine, 12
# with --long (measured 2026-12-22).
# --auto: the default command (`mdpm compile MODEL -o OUT`, --solver auto)
# against the same with --solver fast (the default before auto), in pairs,
# the fast/default ratio measured in the run: a 2000-state chain (the
# target: at least 3x) and models where auto keeps fast (their files byte
# for byte); docs/results/bench-auto.tsv (scripts/bench-auto.sh).  About
# 5 minutes on a quiet 2-core machine, under 1 with --quick.
# --auto-rule: the measurements behind auto's rule, --solver fast against
# --solver pi in pairs over models that cross each of its conditions;
# docs/results/bench-auto-rule.tsv (scripts/bench-auto-rule.sh, ~17 min).
set -eu
cd "$(dirname "$0")/.."
if [ "${1:-}" = "--pi" ]; then
    shift
    exec scripts/bench-pi.sh "$@"
fi
if [ "${1:-}" = "--auto" ]; then
    shift
    exec scripts/bench-auto.sh "$@"
fi
if [ "${1:-}" = "--auto-rule" ]; then
    shift
    exec scripts/bench-auto-rule.sh "$@"
fi
scripts/deps.sh build
command -v gnuplot >/dev/null 2>&1 || {
    if [ "$(id -u)" -eq 0 ]; then SUDO=""; else SUDO="sudo"; fi
    $SUDO apt-get install -y -qq gnuplot-nox >/dev/null
}
[ -d build ] || meson setup build -Dtests=disabled >/dev/null
meson compile -C build >/dev/null
mkdir -p docs/results
build/bench/bench_compile --plot docs/results/bench-plot.tsv "$@" | tee docs/results/bench.tsv
gnuplot <<'GP'
set terminal pngcairo size 900,560 font ",11"
set output 'docs/results/bench-time.png'
set title 'mdpm compile: wall time per benchmark model (2 cores, tol 1e-6)'
set xlabel 'state-action pairs (n x m)'
set ylabel 'seconds'
set logscale xy
set xrange [100:3000]
set key bottom right
set grid
plot 'docs/results/bench-plot.tsv' using 2:4 with points pt 7 ps 1.5 title 'reference (GLPK per LP; extrapolated)', \
     ''                            using 2:3 with points pt 5 ps 1.5 title 'fast (default)', \
     ''                            using 2:5 with points pt 9 ps 1.5 title 'floor: one cold pass over all pairs', \
     ''                            using 2:3:1 with labels offset 0,1.2 font ",9" notitle
GP
echo "wrote docs/results/bench.tsv and docs/results/bench-time.png"
