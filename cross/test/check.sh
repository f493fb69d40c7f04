#!/bin/sh
# SPDX-License-Identifier: MIT
# check.sh -- compare a test image's output with the host's answers.
#
#   check.sh TARGET DATADIR LOG STATUS        compare an existing run
#   check.sh --run BOARD TARGET DATADIR IMAGE run IMAGE with qemu-run.sh first
#
# DATADIR is gen-cases.sh's output (NAME.classify, NAME.query, ...), LOG the
# image's output, STATUS its exit status.  Prints one "PASS ..." or "FAIL ..."
# line per check (the image's self-checks, then classification and query of
# every case), with indented details under a failure; exit 1 if any failed.
# The tolerance is MDPM_CROSS_TOL (default 1e-5, relative; docs/targets.md).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
if [ "${1:-}" = --run ]; then
    [ $# -eq 5 ] || { echo "usage: $0 --run BOARD TARGET DATADIR IMAGE" >&2; exit 2; }
    board=$2 target=$3 data=$4 image=$5
    log=$image.log
    status=0
    "$here/../qemu-run.sh" "$board" "$image" >"$log" 2>"$log.err" || status=$?
else
    [ $# -eq 4 ] || { echo "usage: $0 TARGET DATADIR LOG STATUS" >&2; exit 2; }
    target=$1 data=$2 log=$3 status=$4
fi
tol=${MDPM_CROSS_TOL:-1e-5}
fails=0

if [ "$status" -eq 0 ] && grep -q '^result 0$' "$log"; then
    echo "PASS $target image: exit 0, self-checks passed"
else
    why="exit status $status"
    [ "$status" -eq 124 ] && why="$why (timeout: the image hung)"
    [ "$status" -eq 125 ] && why="$why (the image took a fault or trap)"
    echo "FAIL $target image: $why"
    grep -E '^(err|result)|\*\*\*' "$log" | sed 's/^/    /' | head -n 20
    fails=1
fi
# The float range edge (main.c edge_checks): its own line, not host-compared.
edge=$(grep '^edge ' "$log" | head -n 1 || true)
case $edge in
    *": ok"*) echo "PASS $target $edge" ;;
    "") echo "FAIL $target edge: no edge line in the output" && fails=1 ;;
    *) echo "FAIL $target $edge" && fails=1 ;;
esac

# A-priori bound on the relative error of one float probability
# (docs/targets.md): (8 t + 12 + 2 L + m) 2^-24 with t = max D / sigma,
# L = distinct demonstrated pairs, m = actions.
bound() {
    awk -v dmax="$(cat "$data/$1.dmax")" -v m="$(head -n 1 "$data/$1.classify" | awk '{ print NF - 2 }')" \
        '{ printf "%.3g\n", (8 * dmax / $1 + 12 + 2 * $3 + m) / 16777216 }' "$data/$1.params"
}

for c in $(cat "$data/cases.list"); do
    b=$(bound "$c")
    awk -v name="$c" -v target="$target" -v tol="$tol" -v bound="$b" -f "$here/compare.awk" \
        "$data/$c.classify" "$data/$c.query" "$log" >"$log.$c.cmp"
    cat "$log.$c.cmp"
    grep -q '^FAIL' "$log.$c.cmp" && fails=1
    if awk -v b="$b" -v t="$tol" 'BEGIN { exit !(b > t) }'; then
        echo "    warning: $c: the a-priori bound $b exceeds the tolerance $tol; lower max D / sigma in cases.txt"
    fi
done
exit "$fails"
