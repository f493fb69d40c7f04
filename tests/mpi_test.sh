#!/bin/sh
# SPDX-License-Identifier: MIT
# mpi_test.sh -- mdpm-mpi against mdpm compile (docs/distributed.md).
#
# 1. N = 1, 2, 3 ranks on the examples, the test models and the benchmark
#    models (their generators), with a spread of compile flags: the file is
#    mdpm compile's, byte for byte, in both stores; --solver pi refused,
#    --solver auto fast on a chain;
#    mdpm compile's checks (OUT = MODEL, the model's discount:).
# 2. Faults: a rank killed with SIGKILL, a rank out of memory, SIGTERM to
#    the launcher: non-zero exit within 30 s, no output file, and (for the
#    last two) one message naming the rank.
# 3. Resume after kill -9 of the whole job: bit-identical.
# Skipped (exit 77, saying why) when mdpm-mpi was not built.
set -u
if [ -z "${MDPM_MPI:-}" ] || [ ! -x "${MDPM_MPI:-}" ]; then
    echo "SKIP: mdpm-mpi was not built (no MPI implementation found, or -Dmpi=disabled; scripts/deps.sh test installs MPICH)"
    exit 77
fi
: "${MDPM:?}" "${MDPM_EXAMPLES:?}" "${MDPM_TEST_DATA:?}"
MPIEXEC=${MPIEXEC:-mpiexec}
T=$(mktemp -d "${TMPDIR:-/tmp}/mdpm-mpi-test.XXXXXX")
trap 'rm -rf "$T"' EXIT
fail=0
bad() { echo "FAIL: $*"; fail=1; }

# --- 0. the help pages: an Exit status section on both ---------------------
for h in "--help" "compile --help"; do
    # shellcheck disable=SC2086
    "$MDPM_MPI" $h >"$T/help" 2>&1 && grep -q "^Exit status: " "$T/help" && grep -q "^Example: " "$T/help" \
        || bad "mdpm-mpi $h: exit 0 with an Example and an Exit status section"
done

# --- 1. byte for byte ------------------------------------------------------
"$MDPM" gen random --states 30 --actions 5 --branch 0.2:0.4 --seed 1 -o "$T/random-30x5.mdp"
"$MDPM" gen random --states 50 --actions 10 --branch 0.2:0.4 --seed 2 -o "$T/random-50x10.mdp"
"$MDPM" gen clusters --link 0.3 -o "$T/clusters.mdp"
"$MDPM" gen grid --width 20 --height 20 -o "$T/grid-400x4.mdp"
"$MDPM" gen grid --width 10 --height 10 --slip 0.2 -o "$T/slip-10x10.mdp"
"$MDPM" gen grid --width 20 --height 20 --slip 0.2 -o "$T/slip-20x20.mdp"
# for the jobs killed or interrupted mid-compile: ~15 s on 2 quiet cores, so
# the signal never arrives after the job has finished (20x20 takes ~2 s)
"$MDPM" gen grid --width 30 --height 30 --slip 0.2 -o "$T/slip-30x30.mdp"
printf '0 1 0.5\n1 2 0.25\n0 2 0.75\n' > "$T/corridor.tsv"

# model|flags; every model with the defaults, some with others
cases="$MDPM_EXAMPLES/fig1.mdp|
$MDPM_EXAMPLES/grid.mdp|
$MDPM_EXAMPLES/grid.mdp|--precision f32 --solver reference
$MDPM_EXAMPLES/grid.mdp|--ground zero-one --no-names --precision u8
$MDPM_EXAMPLES/grid8.mdp|--threads 2
$MDPM_TEST_DATA/models/corridor.mdp|
$MDPM_TEST_DATA/models/corridor.mdp|--ground $T/corridor.tsv --max-iter 0
$MDPM_TEST_DATA/models/corridor.mdp|--ground $T/corridor.tsv --reward-weight 0.3
$T/random-30x5.mdp|
$T/random-30x5.mdp|--reward-weight 0.1 --gamma 0.8 --tol 1e-4
$T/random-50x10.mdp|--threads 2 --precision f32
$T/clusters.mdp|
$T/clusters.mdp|--max-iter 7 --gamma 0.97
$T/grid-400x4.mdp|
$T/slip-10x10.mdp|--reward-weight 0.05 --precision u8
$MDPM_EXAMPLES/grid.mdp|--store states
$MDPM_TEST_DATA/models/corridor.mdp|--store states --ground $T/corridor.tsv --reward-weight 0.3 --precision f32
$T/random-30x5.mdp|--store states --reward-weight 0.1 --precision u8
$MDPM_TEST_DATA/models/obs_rewards.POMDP|--ignore-observations --reward-weight 0.2"
echo "$cases" | while IFS='|' read -r model flags; do
    [ -f "$model" ] || { echo "SKIP case: $model missing"; continue; }
    # shellcheck disable=SC2086
    "$MDPM" compile "$model" -o "$T/ref.mdpm" -q --learner paper $flags < /dev/null || { bad "mdpm compile $model $flags"; continue; }
    for n in 1 2 3; do
        # shellcheck disable=SC2086
        if ! "$MPIEXEC" -n $n "$MDPM_MPI" compile "$model" -o "$T/mpi.mdpm" -q $flags < /dev/null; then
            bad "mdpm-mpi -n $n $model $flags: exit $?"
        elif ! cmp -s "$T/ref.mdpm" "$T/mpi.mdpm"; then
            bad "mdpm-mpi -n $n $model $flags: not the file mdpm compile writes"
        else
            echo "ok: -n $n $(basename "$model") $flags"
        fi
        rm -f "$T/mpi.mdpm"
    done
done | tee "$T/log1"
grep -q '^FAIL' "$T/log1" && fail=1
# standard output, and the file mdpm compile writes to it
"$MDPM" compile "$MDPM_EXAMPLES/grid.mdp" -o - -q --learner paper > "$T/ref.out"
"$MPIEXEC" -n 2 "$MDPM_MPI" compile "$MDPM_EXAMPLES/grid.mdp" -o - -q > "$T/mpi.out" &&
    cmp -s "$T/ref.out" "$T/mpi.out" && echo "ok: -n 2 -o -" || bad "-o - differs"

# --solver auto (the default) over ranks is fast, as parts are: on a chain,
# where mdpm compile's auto picks policy iteration, the --solver fast file
"$MDPM" gen random --states 60 --actions 1 --branch 0.05:0.1 --seed 4 -o "$T/chain.mdp"
"$MDPM" compile "$T/chain.mdp" -o "$T/ref.mdpm" -q --learner paper --solver fast
"$MDPM" compile "$T/chain.mdp" -o "$T/auto.mdpm" -q --learner paper
cmp -s "$T/ref.mdpm" "$T/auto.mdpm" && bad "mdpm compile's auto did not pick pi on the chain (the next check tests nothing)"
"$MPIEXEC" -n 2 "$MDPM_MPI" compile "$T/chain.mdp" -o "$T/mpi.mdpm" -q < /dev/null &&
    cmp -s "$T/ref.mdpm" "$T/mpi.mdpm" && echo "ok: -n 2 auto on a chain: the --solver fast file" ||
    bad "-n 2 auto on a chain: not the --solver fast file"
rm -f "$T/mpi.mdpm"

# a usage error: said once, exit 2, as mdpm compile
"$MPIEXEC" -n 3 "$MDPM_MPI" compile "$MDPM_EXAMPLES/grid.mdp" -o "$T/u.mdpm" --bogus 2> "$T/usage.err" < /dev/null
rc=$?
[ $rc -eq 2 ] || bad "usage error: exit $rc, not 2"
[ "$(grep -c 'unknown option' "$T/usage.err")" -eq 1 ] || bad "usage error: not said once: $(cat "$T/usage.err")"
[ -f "$T/u.mdpm" ] && bad "usage error: an output file is there"
echo "ok: usage error said once, exit $rc"

# --solver pi: refused in one line, exit 2, no file
"$MPIEXEC" -n 2 "$MDPM_MPI" compile "$MDPM_EXAMPLES/grid.mdp" -o "$T/pi.mdpm" --solver pi 2> "$T/pi.err" < /dev/null
rc=$?
[ $rc -eq 2 ] || bad "--solver pi: exit $rc, not 2"
[ "$(wc -l < "$T/pi.err")" -eq 1 ] && grep -q 'solver pi' "$T/pi.err" || bad "--solver pi: not one line: $(cat "$T/pi.err")"
[ -f "$T/pi.mdpm" ] && bad "--solver pi: an output file is there"
echo "ok: --solver pi refused, exit $rc"
# mdpm compile's checks: OUT the model itself is refused, the model untouched
cp "$MDPM_EXAMPLES/fig1.mdp" "$T/self.mdp"
"$MPIEXEC" -n 2 "$MDPM_MPI" compile "$T/self.mdp" -o "$T/self.mdp" 2> "$T/self.err" < /dev/null
rc=$?
[ $rc -eq 2 ] && cmp -s "$MDPM_EXAMPLES/fig1.mdp" "$T/self.mdp" && grep -q 'same file' "$T/self.err" ||
    bad "OUT = MODEL: exit $rc, $(cat "$T/self.err")"
echo "ok: OUT = MODEL refused, exit $rc"
# the model's discount: is the default gamma, said once
"$MPIEXEC" -n 2 "$MDPM_MPI" compile "$MDPM_EXAMPLES/fig1.mdp" -o "$T/disc.mdpm" 2> "$T/disc.err" < /dev/null ||
    bad "discount: exit $?"
[ "$(grep -c "from the model's discount" "$T/disc.err")" -eq 1 ] || bad "discount note not said once: $(cat "$T/disc.err")"
echo "ok: discount note said once"

# the pids of a job's ranks, from its first line on stderr
rank_pids() { sed -n 's/^mdpm-mpi: .* ranks: //p' "$1" | grep -o '([0-9]*@' | tr -d '(@'; }
wait_for_line() { # file: until the ranks line is there (at most 20 s)
    k=0; while [ $k -lt 200 ] && ! grep -q ' ranks: ' "$1" 2>/dev/null; do sleep 0.1; k=$((k + 1)); done
}

# --- 2. faults ------------------------------------------------------------
# a rank killed outright
"$MPIEXEC" -n 3 "$MDPM_MPI" compile "$T/slip-30x30.mdp" -o "$T/killed.mdpm" --threads 1 2> "$T/killed.err" &
job=$!
wait_for_line "$T/killed.err"
sleep 1
victim=$(rank_pids "$T/killed.err" | sed -n 2p)
if [ -z "$victim" ]; then
    bad "kill: no pid of rank 1 in $(cat "$T/killed.err")"
    kill "$job" 2>/dev/null
else
    t0=$(date +%s)
    kill -9 "$victim"
    wait "$job"; rc=$?
    dt=$(( $(date +%s) - t0 ))
    [ $rc -ne 0 ] || bad "kill: exit 0 after a rank was killed"
    [ $dt -le 30 ] || bad "kill: the job took $dt s to end"
    ls "$T"/killed.mdpm* >/dev/null 2>&1 && bad "kill: an output file is there"
    echo "ok: rank 1 killed: exit $rc after $dt s, no output"
fi

# a rank out of memory (its address space limited) says so, naming itself
# (30x30: a rank needs well over 150 MB, MPI's start and the model well under)
"$MPIEXEC" -n 1 "$MDPM_MPI" compile "$T/slip-30x30.mdp" -o "$T/nomem.mdpm" -q : \
    -n 1 sh -c "ulimit -v 150000; exec \"$MDPM_MPI\" compile \"$T/slip-30x30.mdp\" -o \"$T/nomem.mdpm\" -q" \
    2> "$T/nomem.err"
rc=$?
[ $rc -eq 1 ] || bad "out of memory: exit $rc, not 1"
[ "$(grep -c . "$T/nomem.err")" -eq 1 ] && grep -q '^mdpm-mpi: rank 1 of 2: .*out of memory' "$T/nomem.err" ||
    bad "out of memory: not one message naming rank 1: $(cat "$T/nomem.err")"
ls "$T"/nomem.mdpm* >/dev/null 2>&1 && bad "out of memory: an output file is there"
echo "ok: rank 1 out of memory: exit $rc, $(cat "$T/nomem.err")"

# SIGTERM to the launcher: 143, as mdpm compile
"$MPIEXEC" -n 2 "$MDPM_MPI" compile "$T/slip-30x30.mdp" -o "$T/term.mdpm" --threads 1 2> "$T/term.err" &
job=$!
wait_for_line "$T/term.err"
sleep 1
kill -TERM "$job"
wait "$job"; rc=$?
[ $rc -eq 143 ] || bad "SIGTERM: exit $rc, not 143"
grep -q 'interrupted by SIGTERM' "$T/term.err" || bad "SIGTERM: no message: $(cat "$T/term.err")"
ls "$T"/term.mdpm* >/dev/null 2>&1 && bad "SIGTERM: an output file is there"
echo "ok: SIGTERM: exit $rc"

# --- 3. resume after kill -9 of the whole job -----------------------------
"$MDPM" compile "$T/slip-20x20.mdp" -o "$T/ref20.mdpm" -q --learner paper
ck="$T/ck"
"$MPIEXEC" -n 3 "$MDPM_MPI" compile "$T/slip-20x20.mdp" -o "$T/res.mdpm" --threads 1 \
    --checkpoint "$ck" --checkpoint-every 3 2> "$T/res.err" &
job=$!
wait_for_line "$T/res.err"
# until every rank has its second checkpoint (iteration 6: the first file)
k=0
while [ $k -lt 300 ] && ! { [ -f "$ck.r0" ] && [ -f "$ck.r1" ] && [ -f "$ck.r2" ]; }; do sleep 0.1; k=$((k + 1)); done
# shellcheck disable=SC2046
kill -9 $(rank_pids "$T/res.err") "$job" 2>/dev/null
wait "$job" 2>/dev/null
ls "$ck".r* >/dev/null 2>&1 || bad "resume: no checkpoint was written before the kill"
[ -f "$T/res.mdpm" ] && bad "resume: the killed job left an output file"
"$MPIEXEC" -n 3 "$MDPM_MPI" compile "$T/slip-20x20.mdp" -o "$T/res.mdpm" --threads 1 -q \
    --checkpoint "$ck" --checkpoint-every 3 --resume || bad "resume: exit $?"
cmp -s "$T/ref20.mdpm" "$T/res.mdpm" && echo "ok: resumed after kill -9: the same file" ||
    bad "resume: not the file mdpm compile writes"
ls "$ck".r* >/dev/null 2>&1 && bad "resume: checkpoints left after success"

[ $fail -eq 0 ] && echo "all mdpm-mpi tests passed"
exit $fail
