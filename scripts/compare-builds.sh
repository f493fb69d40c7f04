#!/bin/sh
# SPDX-License-Identifier: MIT
# compare-builds.sh -- do two builds of mdpm compile the same metric files?
#
# Usage: scripts/compare-builds.sh OLD_BUILD NEW_BUILD [MODEL.mdp ...]
#
# OLD_BUILD and NEW_BUILD are Meson build directories (each with tools/mdpm),
# say one of the commit before a change and one after it.  Without models:
# the benchmark's models (bench/bench_models.h) as `mdpm gen` writes them,
# and examples/*.mdp.  Each model is compiled by both builds with
# --threads 1, --threads 2, and once killed (-9) after its first checkpoint
# and resumed; every metric file is compared byte for byte (cmp) with the
# old build's --threads 1 file, and so is `mdpm dump --pairs` of it.  The
# metric file holds f32 values: a change below that resolution shows only
# in the counts `mdpm inspect` prints, which are compared too.
# MDPM_COMPARE_ARGS: more options for every compile, say "--solver pi" or
# "--store states" (word-split).
# Exit 0 when everything is identical, 1 otherwise.
set -eu
[ $# -ge 2 ] || {
    sed -n '2,/^set -eu/p' "$0" | sed '$d; s/^# \{0,1\}//' >&2
    exit 2
}
old=$1 new=$2
shift 2
root=$(cd "$(dirname "$0")/.." && pwd)
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
for b in "$old" "$new"; do
    [ -x "$b/tools/mdpm" ] || {
        echo "compare-builds.sh: no $b/tools/mdpm" >&2
        exit 2
    }
done
O=$old/tools/mdpm
X=${MDPM_COMPARE_ARGS:-}
if [ $# -eq 0 ]; then
    "$O" gen random --states 30 --actions 5 --branch 0.2:0.4 --seed 1 -o "$T/random-30x5.mdp"
    "$O" gen random --states 50 --actions 10 --branch 0.2:0.4 --seed 2 -o "$T/random-50x10.mdp"
    "$O" gen random --states 100 --actions 10 --branch 0.2:0.4 --seed 3 -o "$T/random-100x10.mdp"
    "$O" gen random --states 200 --actions 10 --branch 0.05 --seed 4 -o "$T/random-200x10-5.mdp"
    "$O" gen clusters --link 0.3 -o "$T/clusters-72x5.mdp"
    "$O" gen grid --width 20 --height 20 -o "$T/grid-400x4.mdp"
    set -- "$T"/*.mdp "$root"/examples/*.mdp
fi
fail=0
same() { # what, file1, file2
    if cmp -s "$2" "$3"; then
        echo "  same: $1"
    else
        echo "  DIFFERENT: $1"
        fail=1
    fi
}
for m in "$@"; do
    name=$(basename "$m" .mdp)
    echo "$name:"
    # shellcheck disable=SC2086 # X: options, word-split on purpose
    "$O" compile "$m" -o "$T/ref.mdpm" --quiet --threads 1 $X
    "$O" dump "$T/ref.mdpm" --pairs >"$T/ref.pairs"
    "$O" inspect "$T/ref.mdpm" | grep -v '^file' >"$T/ref.info" || true
    for b in old new; do
        eval "M=\$$b/tools/mdpm"
        for t in 1 2; do
            # shellcheck disable=SC2086
            "$M" compile "$m" -o "$T/$b$t.mdpm" --quiet --threads $t $X
            same "$b build, --threads $t, metric file" "$T/ref.mdpm" "$T/$b$t.mdpm"
        done
        "$M" dump "$T/${b}1.mdpm" --pairs >"$T/$b.pairs"
        same "$b build, dump --pairs" "$T/ref.pairs" "$T/$b.pairs"
        "$M" inspect "$T/${b}1.mdpm" | grep -v '^file' >"$T/$b.info" || true
        same "$b build, inspect" "$T/ref.info" "$T/$b.info"
        # killed after its first checkpoint, then resumed
        rm -f "$T/ck" "$T/res.mdpm"
        # shellcheck disable=SC2086
        "$M" compile "$m" -o "$T/res.mdpm" --quiet --checkpoint "$T/ck" --checkpoint-every 2 $X &
        pid=$!
        i=0
        while [ $i -lt 600 ] && [ ! -s "$T/ck" ] && kill -0 $pid 2>/dev/null; do
            sleep 0.05
            i=$((i + 1))
        done
        kill -9 $pid 2>/dev/null || true
        wait $pid 2>/dev/null || true
        how="resumed"
        [ -e "$T/res.mdpm" ] && how="finished before the kill"
        # shellcheck disable=SC2086
        "$M" compile "$m" -o "$T/res.mdpm" --quiet --checkpoint "$T/ck" --checkpoint-every 2 --resume $X
        same "$b build, killed and resumed ($how)" "$T/ref.mdpm" "$T/res.mdpm"
    done
done
[ $fail -eq 0 ] && echo "compare-builds.sh: identical" || echo "compare-builds.sh: DIFFERENCES"
exit $fail
