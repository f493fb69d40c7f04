#!/bin/sh
# SPDX-License-Identifier: MIT
# sanitize.sh -- the hostile-input checks that need instrumented builds
# (docs/security.md):
#   1. build-asan: the whole `meson test` suite (unit, CLI, reference, fuzz
#      corpus replay) under AddressSanitizer + UndefinedBehaviorSanitizer,
#      with leak detection; any report fails the run;
#   2. build-valgrind: a plain build of the `mdpm` tool, run under valgrind
#      (memcheck, --leak-check=full) on representative commands -- compile,
#      classify, query, inspect, verify, dump, export-c, gen -- and on
#      failing inputs; any memcheck error or leak fails the run.
# (ASan and valgrind do not mix, hence two builds.)
#
# Usage: scripts/sanitize.sh [meson test args...]   e.g. --suite fuzz
# Environment: SANITIZE_SKIP_ASAN=1 or SANITIZE_SKIP_VALGRIND=1 to run one half.
set -eu
cd "$(dirname "$0")/.."
root=$(pwd)
asan_failed=0
scripts/deps.sh test
if ! command -v valgrind >/dev/null 2>&1; then
    echo "sanitize.sh: installing: valgrind" >&2
    if [ "$(id -u)" -eq 0 ]; then SUDO=""; else SUDO="sudo"; fi
    export DEBIAN_FRONTEND=noninteractive
    $SUDO apt-get update -qq
    $SUDO apt-get install -y -qq --no-install-recommends valgrind >/dev/null
fi

# ---------------------------------------------------------- ASan + UBSan
if [ -z "${SANITIZE_SKIP_ASAN:-}" ]; then
    # cross_tests=disabled: the QEMU/size tests run cross compilers, not
    # this build's code, so sanitizers add nothing there.
    [ -d build-asan ] ||
        meson setup build-asan -Db_sanitize=address,undefined -Db_lundef=false \
            -Dbuildtype=debugoptimized -Dcross_tests=disabled >/dev/null
    meson compile -C build-asan >/dev/null || meson compile -C build-asan
    # halt_on_error: a UBSan report fails the test instead of scrolling by.
    ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:halt_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1
    UBSAN_OPTIONS=halt_on_error=1:abort_on_error=1:print_stacktrace=1
    export ASAN_OPTIONS UBSAN_OPTIONS
    # Every test but 'consumer', 'firmware-consumer' and 'pip' (they
    # configure and build mdpm afresh, as a subproject, with CMake, from
    # pkg-config, with pip: packaging, not instrumented code), 'api-doc' (a
    # script reading the headers),
    # 'text' (11,000 runs of the tool: what it checks is the bytes printed,
    # and the fuzzers below put hostile bytes through every reader under
    # ASan), 'python' (the interpreter would need the ASan runtime preloaded)
    # and 'mpi' (mpiexec launches; the library's partitioned compile runs
    # here as 'part'), unless tests are named on the command line.  A failure here does not stop the
    # valgrind half; both are reported.  'bench-models' runs on two
    # small models here: instrumented, 100x10, 200x10 and the 400-state
    # grid would take most of CI's time, and they run uninstrumented in the
    # suite itself.
    if [ $# -eq 0 ]; then
        # shellcheck disable=SC2046 # test names are single words
        set -- $(meson test -C build-asan --list 2>/dev/null | sed -n 's|^.* / ||p' |
            grep -vxE 'consumer|firmware-consumer|api-doc|pip|cross|size|text|python|mpi')
    fi
    MDPM_TEST_MODELS=random-30x5,clusters-72x5 \
        meson test -C build-asan --print-errorlogs --timeout-multiplier 3 "$@" || asan_failed=1
    unset ASAN_OPTIONS UBSAN_OPTIONS
fi

# --------------------------------------------------------------- valgrind
if [ -n "${SANITIZE_SKIP_VALGRIND:-}" ]; then
    [ "$asan_failed" -eq 0 ] || { echo "sanitize.sh: FAILED (ASan/UBSan test suite)" >&2; exit 1; }
    exit 0
fi
[ -d build-valgrind ] ||
    meson setup build-valgrind -Dtests=disabled -Dbuildtype=debugoptimized >/dev/null
meson compile -C build-valgrind tools/mdpm:executable >/dev/null || meson compile -C build-valgrind tools/mdpm:executable
MDPM=$root/build-valgrind/tools/mdpm
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT INT TERM
EX=$root/examples
C=$root/tests/fuzz/corpus

VG_ERR=99 # distinct from mdpm's own exit statuses (0, 1, 2)
fails=0
runs=0
# vg STATUS DESCRIPTION ARGS...: run `mdpm ARGS` under memcheck; it must exit
# with STATUS and memcheck must report no error and no leak.
vg() {
    want=$1
    what=$2
    shift 2
    runs=$((runs + 1))
    set +e
    valgrind -q --leak-check=full --show-leak-kinds=definite,indirect,possible \
        --errors-for-leak-kinds=definite,indirect,possible --error-exitcode=$VG_ERR \
        --log-file="$T/vg.log" "$MDPM" "$@" >"$T/out" 2>"$T/err" </dev/null
    st=$?
    set -e
    if [ "$st" -eq "$VG_ERR" ] || [ -s "$T/vg.log" ]; then
        fails=$((fails + 1))
        echo "FAIL (valgrind): $what: mdpm $*" >&2
        sed 's/^/    /' "$T/vg.log" | head -40 >&2
    elif [ "$st" -ne "$want" ]; then
        fails=$((fails + 1))
        echo "FAIL (exit $st, wanted $want): $what: mdpm $*" >&2
        sed 's/^/    /' "$T/err" | head -5 >&2
    else
        echo "ok: $what" >&2
    fi
}

# Inputs.
printf 's1 a\ns1 a\ns2 b\ns3 c\n' >"$T/fig1.demo"
printf 's1 a\nnowhere b\n' >"$T/bad.demo"
printf '0 1 0.5\n1 2 0.5\n0 2 1\n' >"$T/corridor.tsv"
printf '0 1 0.5\n' >"$T/missing.tsv"

# Generators and the compiler (both solvers, threads, every precision).
vg 0 "gen random" gen random --states 6 --actions 2 --seed 3 -o "$T/r.mdp"
vg 0 "gen grid" gen grid --width 3 --height 3 --slip 0.1 -o "$T/g.mdp"
vg 0 "gen clusters" gen clusters -o "$T/c.mdp"
vg 0 "compile fig1 f32" compile "$EX/fig1.mdp" -o "$T/fig1.mdpm" --precision f32 --quiet
vg 0 "compile grid (names, threads)" compile "$EX/grid.mdp" -o "$T/grid.mdpm" --tol 1e-3 \
    --threads 2 --quiet
vg 0 "compile reference solver" compile "$T/r.mdp" -o "$T/r.mdpm" --solver reference --quiet
vg 0 "compile u8, rewards, no names" compile "$T/g.mdp" -o "$T/g.mdpm" --precision u8 \
    --reward-weight 0.05 --no-names --quiet
vg 0 "compile --ground FILE" compile "$root/tests/data/models/corridor.mdp" -o "$T/co.mdpm" \
    --ground "$T/corridor.tsv" --quiet
vg 0 "compile --max-iter 0" compile "$EX/fig1.mdp" -o "$T/m0.mdpm" --max-iter 0 --quiet
vg 0 "compile with progress" compile "$EX/fig1.mdp" -o "$T/p.mdpm"
# Reading metric files.
vg 0 "inspect" inspect "$T/fig1.mdpm"
vg 0 "inspect --json" inspect "$T/g.mdpm" --json
vg 0 "verify" verify "$T/grid.mdpm"
vg 0 "dump --states" dump "$T/fig1.mdpm" --states
vg 0 "dump --pairs" dump "$T/g.mdpm" --pairs
vg 0 "export-c" export-c "$T/fig1.mdpm" --name fig1 -o "$T/fig1.h"
vg 0 "classify --sigma 0.1" classify "$T/fig1.mdpm" "$T/fig1.demo" --sigma 0.1 --names
vg 0 "classify --sigma auto" classify "$T/grid.mdpm" "$EX/grid.demo"
for s in variance random biased permutation; do
    vg 0 "query --strategy $s" query "$T/grid.mdpm" "$EX/grid.demo" --strategy $s --sigma 0.2
done
# Failing inputs: every error path must free what it took.
vg 2 "unknown command" frobnicate
vg 2 "usage error" compile "$EX/fig1.mdp" -o "$T/x.mdpm" --gamma abc
vg 1 "missing model" compile "$T/none.mdp" -o "$T/x.mdpm"
vg 2 "output into a missing directory" compile "$EX/fig1.mdp" -o "$T/no/dir.mdpm" --quiet
vg 2 "bad ground file" compile "$root/tests/data/models/corridor.mdp" -o "$T/x.mdpm" \
    --ground "$T/missing.tsv" --quiet
for f in "$C"/model/err3-*.mdp "$C"/model/err21-*.mdp; do
    vg 2 "malformed model $(basename "$f")" compile "$f" -o "$T/x.mdpm" --quiet
done
[ -e "$T/x.mdpm" ] && { echo "FAIL: a failed compile left $T/x.mdpm" >&2; fails=$((fails + 1)); }
for f in err6-truncated err7-text err11-crc-mismatch err13-max-counts err16-offset-wraps \
    err17-overlapping-names err18-name-without-terminator err19-nan-distance; do
    vg 1 "verify $f" verify "$C/metric/$f.bin"
done
vg 1 "dump a corrupt file" dump "$C/metric/err11-value-flipped.bin" --pairs
vg 1 "classify a corrupt metric" classify "$C/metric/err14-trailing-bytes.bin" "$T/fig1.demo"
vg 2 "classify a malformed demo" classify "$T/fig1.mdpm" "$T/bad.demo" --sigma 0.1
for f in "$C"/demo/err3-*.demo; do
    vg 2 "malformed demo $(basename "$f")" classify "$T/fig1.mdpm" "$f" --sigma 0.1
done

echo "sanitize.sh: valgrind: $((runs - fails)) of $runs commands clean" >&2
[ "$asan_failed" -eq 0 ] || echo "sanitize.sh: FAILED: the test suite under ASan/UBSan (above)" >&2
[ "$fails" -eq 0 ] || echo "sanitize.sh: FAILED: $fails commands under valgrind (above)" >&2
[ "$asan_failed" -eq 0 ] && [ "$fails" -eq 0 ] || exit 1
echo "sanitize.sh: ok" >&2
