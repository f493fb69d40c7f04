#!/bin/bash
# SPDX-License-Identifier: MIT
# fuzz.sh -- build the libFuzzer targets of tests/fuzz/ with clang
# (-fsanitize=fuzzer,address,undefined) in build-fuzz/ and run each for a
# bounded time, starting from the seed corpora in tests/fuzz/corpus/.
# Fails (exit 1) when any target finds a crash, a sanitizer report, an
# invariant violation, a leak, a timeout or an out-of-memory; the inputs are
# saved under build-fuzz/artifacts/<target>/ and listed at the end.
#
# Usage: scripts/fuzz.sh [TARGET...]     targets: model demo ground metric metric-float
# Environment:
#   FUZZ_SECONDS   seconds per target (default 30)
#   FUZZ_JOBS      targets run side by side (default: number of CPUs, at most 2)
#   FUZZ_BUILD     build directory (default build-fuzz)
#   FUZZ_ARGS      extra libFuzzer flags for every target, e.g. -seed=1, or
#                  "-fork=1 -ignore_crashes=1" to keep fuzzing after a crash and
#                  collect every distinct finding of the run (still a failure)
#   CC             the clang to use (default clang)
# New interesting inputs accumulate in build-fuzz/corpus/<target>/ across runs;
# copy the valuable ones into tests/fuzz/corpus/<reader>/ (tests/fuzz/README.md).
set -euo pipefail
cd "$(dirname "$0")/.."

FUZZ_SECONDS=${FUZZ_SECONDS:-30}
FUZZ_BUILD=${FUZZ_BUILD:-build-fuzz}
FUZZ_ARGS=${FUZZ_ARGS:-}
CC=${CC:-clang}
ncpu=$(getconf _NPROCESSORS_ONLN 2>/dev/null || echo 1)
FUZZ_JOBS=${FUZZ_JOBS:-$((ncpu < 2 ? 1 : 2))}
all_targets="model demo ground metric metric-float"
targets=${*:-$all_targets}
for t in $targets; do
    case " $all_targets " in *" $t "*) ;; *) echo "fuzz.sh: unknown target '$t' (have: $all_targets)" >&2; exit 2 ;; esac
done

# ------------------------------------------------------------ dependencies
# The library's own build dependencies (GLPK, ...), then clang and the
# compiler-rt package that holds libFuzzer and the sanitizer runtimes.
scripts/deps.sh build
need=""
command -v "$CC" >/dev/null 2>&1 || need="clang"
if [ -z "$need" ]; then
    major=$("$CC" -dumpversion | cut -d. -f1)
    dpkg-query -W -f='${Status}' "libclang-rt-$major-dev" 2>/dev/null | grep -q "install ok installed" ||
        need="libclang-rt-$major-dev"
fi
if [ -n "$need" ]; then
    echo "fuzz.sh: installing: $need" >&2
    if [ "$(id -u)" -eq 0 ]; then SUDO=""; else SUDO="sudo"; fi
    export DEBIAN_FRONTEND=noninteractive
    $SUDO apt-get update -qq
    $SUDO apt-get install -y -qq --no-install-recommends $need >/dev/null
    if [ "$need" = clang ]; then # now the matching runtime package
        major=$("$CC" -dumpversion | cut -d. -f1)
        $SUDO apt-get install -y -qq --no-install-recommends "libclang-rt-$major-dev" >/dev/null
    fi
fi

# ------------------------------------------------------------------ build
# Direct clang commands: every library source with coverage instrumentation
# (fuzzer-no-link) and the sanitizers, each harness linked with libFuzzer.
# The float runtime (what microcontrollers run) is built a second time.
B=$FUZZ_BUILD
rm -rf "$B/obj" # objects of files since moved or removed would link too
mkdir -p "$B/obj/host" "$B/obj/rt" "$B/obj/rt-float" "$B/config"
# The build configuration Meson generates (lib/host/mdpm_config.h.in).
sed 's/@MDPM_HAVE_THREADS@/1/' lib/host/mdpm_config.h.in >"$B/config/mdpm_config.h"
# ... and the version header (include/mdpm/meson.build), from project()'s version.
mkdir -p "$B/config/mdpm"
ver=$(sed -n "s/^ *version : '\([0-9]*\.[0-9]*\.[0-9]*\)',$/\1/p" meson.build | head -n 1)
[ -n "$ver" ] || { echo "fuzz.sh: no project version in meson.build" >&2; exit 1; }
sed -e "s/@MDPM_VERSION_STRING@/$ver/" \
    -e "s/@MDPM_VERSION_MAJOR@/${ver%%.*}/" \
    -e "s/@MDPM_VERSION_MINOR@/$(echo "$ver" | cut -d. -f2)/" \
    -e "s/@MDPM_VERSION_PATCH@/${ver##*.}/" include/mdpm/mdpm_version.h.in >"$B/config/mdpm/mdpm_version.h"
SAN="-fsanitize=address,undefined -fno-sanitize-recover=all"
CFLAGS="-std=c99 -g -O1 -fno-omit-frame-pointer -Iinclude -Ilib/host -I$B/config $SAN"
DEFS="-DMDPM_RT_DOUBLE=1 -DMDPM_HAVE_THREADS=1"
rm -f "$B/compile-failed"
compile() { # obj src flags...: in the background, at most 2 * FUZZ_JOBS at once
    local obj=$1 src=$2
    shift 2
    while [ "$(jobs -rp | wc -l)" -ge $((2 * FUZZ_JOBS)) ]; do wait -n || true; done
    { "$CC" $CFLAGS "$@" -c "$src" -o "$obj" || echo "$src" >>"$B/compile-failed"; } &
}
echo "fuzz.sh: building in $B with $("$CC" --version | head -1)" >&2
# Every source of the host library's rooms (lib/host/*/...).  The two
# solver wings are one unit each (metric/vi/vi_all.c, metric/pi/pi_all.c
# #include their parts): skip the parts, as lib/host/meson.build does.
parts=""
for u in $(find lib/host -name '*_all.c'); do
    for p in $(sed -n 's/^#include "\(.*\.c\)"$/\1/p' "$u"); do parts="$parts $(dirname "$u")/$p"; done
done
for src in $(find lib/host -name '*.c' | sort); do
    case " $parts " in *" $src "*) continue ;; esac
    obj=$(echo "${src#lib/host/}" | tr / _) # rooms may share file names
    compile "$B/obj/host/${obj%.c}.o" "$src" $DEFS -fsanitize=fuzzer-no-link
done
for src in lib/rt/*.c; do
    compile "$B/obj/rt/$(basename "$src" .c).o" "$src" $DEFS -ffreestanding -fsanitize=fuzzer-no-link
    compile "$B/obj/rt-float/$(basename "$src" .c).o" "$src" -ffreestanding -fsanitize=fuzzer-no-link
done
for t in model demo ground metric; do
    compile "$B/obj/fuzz_$t.o" "tests/fuzz/fuzz_$t.c" $DEFS -DMDPM_LIBFUZZER -fsanitize=fuzzer
done
compile "$B/obj/fuzz_metric_float.o" tests/fuzz/fuzz_metric.c -DMDPM_LIBFUZZER -DMDPM_FUZZ_RT_ONLY \
    -fsanitize=fuzzer
wait
if [ -s "$B/compile-failed" ]; then
    echo "fuzz.sh: compilation failed: $(tr '\n' ' ' <"$B/compile-failed")" >&2
    exit 1
fi
LINK="$CC $SAN -fsanitize=fuzzer -g"
for t in model demo ground metric; do
    $LINK -o "$B/fuzz_$t" "$B/obj/fuzz_$t.o" "$B"/obj/host/*.o "$B"/obj/rt/*.o -lglpk -lm -lpthread
done
$LINK -o "$B/fuzz_metric-float" "$B/obj/fuzz_metric_float.o" "$B"/obj/rt-float/*.o -lm

# -------------------------------------------------------------------- run
# max_len: text readers get room for a few hundred lines, metric files for a
# few-state model with names.  rss_limit: the model harness caps its context
# at 16 MiB, so 1 GiB leaves ASan's quarantine room; malloc_limit: no single
# allocation may come near it (limits are checked before allocating).
# timeout: no input may take this long (invariant I3).
declare -A max_len=([model]=8192 [demo]=2048 [ground]=2048 [metric]=8192 [metric-float]=8192)
declare -A seeds=([model]=model [demo]=demo [ground]=ground [metric]=metric [metric-float]=metric)
run_target() {
    local t=$1 s=${seeds[$1]}
    local corpus="$B/corpus/$t" art="$B/artifacts/$t" dict=""
    rm -rf "$art" # artifacts are this run's findings only
    mkdir -p "$corpus" "$art"
    [ -f "tests/fuzz/$s.dict" ] && dict="-dict=tests/fuzz/$s.dict"
    # shellcheck disable=SC2086
    "$B/fuzz_$t" -max_total_time="$FUZZ_SECONDS" -max_len="${max_len[$t]}" \
        -rss_limit_mb=1024 -malloc_limit_mb=64 -timeout=25 -print_final_stats=1 \
        -artifact_prefix="$art/" $dict $FUZZ_ARGS "$corpus" "tests/fuzz/corpus/$s" \
        >"$B/$t.log" 2>&1
}
echo "fuzz.sh: running [$targets] for ${FUZZ_SECONDS}s each, $FUZZ_JOBS at a time" >&2
declare -A pid_of=()
failed=""
reap() { # wait for one target to finish and record its status
    local done_pid="" st=0 t summary
    if wait -n -p done_pid "${pid_of[@]}"; then st=0; else st=$?; fi
    for t in "${!pid_of[@]}"; do
        if [ "${pid_of[$t]}" = "$done_pid" ]; then
            unset "pid_of[$t]"
            summary=$(grep -E '^stat::number_of_executed_units' "$B/$t.log" | tail -1 || true)
            [ -n "$summary" ] || # -fork mode prints no final stats
                summary=$(grep -E '^#[0-9]+: cov' "$B/$t.log" | tail -1 | cut -d' ' -f1-3,6-8 || true)
            # -fork=N -ignore_crashes=1 (see FUZZ_ARGS) exits 0 after crashes:
            # any saved artifact is a failure too.
            if [ "$st" -eq 0 ] && [ -n "$(ls -A "$B/artifacts/$t")" ]; then st=1; fi
            if [ "$st" -ne 0 ]; then
                failed="$failed $t"
                echo "fuzz.sh: $t FAILED (exit $st); log: $B/$t.log" >&2
            else
                echo "fuzz.sh: $t ok: $summary" >&2
            fi
            return
        fi
    done
}
for t in $targets; do
    while [ "${#pid_of[@]}" -ge "$FUZZ_JOBS" ]; do reap; done
    run_target "$t" &
    pid_of[$t]=$!
done
while [ "${#pid_of[@]}" -gt 0 ]; do reap; done

if [ -n "$failed" ]; then
    for t in $failed; do
        echo "----- $t: $B/$t.log (tail)" >&2
        grep -E 'INVARIANT|^  [^ ]|ERROR: [A-Za-z]|runtime error|SUMMARY|Test unit written' "$B/$t.log" |
            head -12 >&2 || true
        ls "$B/artifacts/$t" >&2 || true
    done
    echo "fuzz.sh: FAILED:$failed -- reproduce with $B/fuzz_<target> <artifact>, or" \
         "build-*/tests/fuzz/fuzz_<reader> <artifact> in a meson build" >&2
    exit 1
fi
echo "fuzz.sh: all targets ran ${FUZZ_SECONDS}s without a finding" >&2
