#!/bin/sh
# SPDX-License-Identifier: MIT
# bench-mpi.sh -- mdpm-mpi against mdpm compile on slippery grids
# (docs/distributed.md): wall time of RANKS ranks x 1 thread against one
# process x RANKS threads, in pairs (the order alternating), their median
# ratio; peak memory (RSS) of each rank against the single process; bytes
# exchanged per iteration.  Every output is compared byte for byte.
#
#   scripts/bench-mpi.sh [-b BUILD] [-p PAIRS] [-n RANKS] SIZE...   (e.g. 24 32)
set -eu
build=build pairs=3 ranks=2
while getopts b:p:n: o; do
    case $o in
    b) build=$OPTARG ;;
    p) pairs=$OPTARG ;;
    n) ranks=$OPTARG ;;
    *) exit 2 ;;
    esac
done
shift $((OPTIND - 1))
mdpm=$build/tools/mdpm mpi=$build/tools/mpi/mdpm-mpi
[ -x "$mpi" ] || { echo "bench-mpi.sh: $mpi not built (no MPI found)" >&2; exit 2; }
T=$(mktemp -d "${TMPDIR:-/tmp}/bench-mpi.XXXXXX")
trap 'rm -rf "$T"' EXIT
median() { sort -g | awk '{v[NR] = $1} END {print NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
for size in "$@"; do
    model=$T/g$size.mdp
    "$mdpm" gen grid --width "$size" --height "$size" --slip 0.2 -o "$model"
    : > "$T/ratios"
    k=0
    while [ $k -lt "$pairs" ]; do
        one() {
            /usr/bin/time -f "%e %M" -o "$T/single.time" "$mdpm" compile "$model" -o "$T/single.mdpm" -q --learner paper \
                --threads "$ranks"
        }
        two() {
            /usr/bin/time -f "%e %M" -o "$T/mpi.time" mpiexec -n "$ranks" "$mpi" compile "$model" \
                -o "$T/mpi.mdpm" -q --threads 1 --stats 2> "$T/stats"
        }
        if [ $((k % 2)) -eq 0 ]; then one; two; else two; one; fi
        cmp -s "$T/single.mdpm" "$T/mpi.mdpm" || { echo "bench-mpi.sh: outputs differ" >&2; exit 1; }
        read -r ts ms < "$T/single.time"
        read -r tm _ < "$T/mpi.time"
        rank_mb=$(sed -n 's/.*peak RSS \([0-9.]*\) MB.*/\1/p' "$T/stats" | sort -g | tail -1)
        bytes=$(sed -n 's/.* \([0-9]*\) bytes exchanged per iteration.*/\1/p' "$T/stats" | head -1)
        wait_s=$(sed -n 's/.*of which \([0-9.]*\) s in exchanges.*/\1/p' "$T/stats" | tr '\n' ' ')
        echo "grid ${size}x$size pair $((k + 1)): 1 process x $ranks threads ${ts} s ($((ms / 1024)) MB);" \
            "$ranks ranks x 1 thread ${tm} s (largest rank $rank_mb MB; in exchanges: $wait_s s);" \
            "$bytes bytes per iteration per rank"
        echo "$tm $ts $rank_mb $ms" | awk '{print $1 / $2, $3 * 1024 / $4}' >> "$T/ratios"
        k=$((k + 1))
    done
    echo "grid ${size}x$size: median wall ratio (ranks / threads) $(cut -d' ' -f1 "$T/ratios" | median)," \
        "median memory ratio (largest rank / single) $(cut -d' ' -f2 "$T/ratios" | median)"
    sed 's/^/  /' "$T/stats"
done
