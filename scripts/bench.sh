#!/bin/sh
# bench.sh -- run the compiler benchmark suite and plot it (docs/performance.md).
# Usage: scripts/bench.sh [--quick] [--budget SECONDS] [--verify]
# Writes the table to docs/results/bench.tsv and the plot to
# docs/results/bench-time.png (gnuplot).  Takes ~6 minutes without --quick.
set -eu
cd "$(dirname "$0")/.."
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
