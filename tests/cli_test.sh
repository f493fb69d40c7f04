#!/bin/sh
# cli_test.sh -- the `mdpm` command-line contract: help, exit codes, error
# messages, atomic output, signals, and hand-checked numbers on fig1.
# Needs MDPM (the binary) and MDPM_EXAMPLES (the examples folder).
set -u
MDPM=${MDPM:?set MDPM to the mdpm binary}
EX=${MDPM_EXAMPLES:?set MDPM_EXAMPLES}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0
fail=0
ok() { pass=$((pass + 1)); echo "ok   $1"; }
bad() { fail=$((fail + 1)); echo "FAIL $1"; [ -f "$T/err" ] && sed 's/^/     | /' "$T/err" | head -5; }
# expect STATUS NAME CMD...: run CMD, compare the exit status
expect() {
    want=$1 name=$2
    shift 2
    "$@" >"$T/out" 2>"$T/err"
    got=$?
    if [ "$got" -eq "$want" ]; then ok "$name"; else bad "$name (exit $got, want $want)"; fi
}

# --- help everywhere, usage errors exit 2 with a hint
expect 0 "mdpm --help" "$MDPM" --help
expect 0 "mdpm --version" "$MDPM" --version
for c in compile inspect verify dump classify query export-c; do
    expect 0 "mdpm $c --help" "$MDPM" $c --help
    grep -q "^usage: mdpm $c" "$T/out" || bad "mdpm $c --help prints usage"
done
expect 2 "no command" "$MDPM"
expect 2 "unknown command" "$MDPM" frobnicate
expect 2 "compile without args" "$MDPM" compile
grep -q "Try 'mdpm compile --help'" "$T/err" && ok "usage error gives a hint" || bad "usage error gives a hint"
expect 2 "unknown option" "$MDPM" compile "$EX/fig1.mdp" -o "$T/x" --frob
expect 2 "non-numeric gamma" "$MDPM" compile "$EX/fig1.mdp" -o "$T/x" --gamma abc
expect 2 "gamma above 1" "$MDPM" compile "$EX/fig1.mdp" -o "$T/x" --gamma 1.5
expect 2 "weights above 1" "$MDPM" compile "$EX/fig1.mdp" -o "$T/x" --ground-weight 0.7 --reward-weight 0.4
expect 2 "bad precision" "$MDPM" compile "$EX/fig1.mdp" -o "$T/x" --precision f16
expect 2 "dump needs a mode" "$MDPM" dump "$T/x"
[ -e "$T/x" ] && bad "no output after usage errors" || ok "no output after usage errors"

# --- fig1 by hand: d*(s1,s2) = 1 - gamma, the rest 1
expect 0 "compile fig1" "$MDPM" compile "$EX/fig1.mdp" -o "$T/fig1.mdpm" --precision f32 --tol 1e-9 --quiet
[ -s "$T/err" ] && bad "--quiet prints nothing" || ok "--quiet prints nothing"
expect 0 "dump --states" "$MDPM" dump "$T/fig1.mdpm" --states
if awk -F'\t' 'NR==1 { if ($0 != "x\ty\tdist") exit 1; next }
    { want = ($1 == $2) ? 0 : (($1 + $2 == 1) ? 0.1 : 1); d = $3 - want; if (d < 0) d = -d; if (d > 1e-6) exit 1; n++ }
    END { exit n == 9 ? 0 : 1 }' "$T/out"; then ok "fig1 d* matches the hand derivation"; else bad "fig1 d* matches the hand derivation"; fi
expect 0 "dump --pairs" "$MDPM" dump "$T/fig1.mdpm" --pairs
[ "$(head -n 1 "$T/out")" = "$(printf 'x\ta\ty\tb\tdist')" ] && ok "pairs header" || bad "pairs header"
[ "$(wc -l <"$T/out")" -eq 82 ] && ok "pairs has (nm)^2 lines" || bad "pairs has (nm)^2 lines"
# (s1,a)-(s2,b): both go to s1: c_g = 0.1;  (s1,a)-(s2,a): 0.1 + 0.9 * 0.1
awk -F'\t' '$1==0 && $2==0 && $3==1 && $4==1 { if ($5 < 0.0999999 || $5 > 0.1000001) exit 1; f++ }
    $1==0 && $2==0 && $3==1 && $4==0 { if ($5 < 0.1899999 || $5 > 0.1900001) exit 1; f++ }
    END { exit f == 2 ? 0 : 1 }' "$T/out" && ok "fig1 D by hand" || bad "fig1 D by hand"
expect 0 "verify good file" "$MDPM" verify "$T/fig1.mdpm"
expect 0 "inspect" "$MDPM" inspect "$T/fig1.mdpm"
grep -q "converged" "$T/out" && ok "inspect says converged" || bad "inspect says converged"
expect 0 "inspect --json" "$MDPM" inspect "$T/fig1.mdpm" --json
if command -v python3 >/dev/null && python3 -c 'import json,sys; j=json.load(open(sys.argv[1])); assert j["states"]==3 and j["actions"]==3 and j["precision"]=="f32" and j["state_names"]==["s1","s2","s3"]' "$T/out" 2>/dev/null; then
    ok "inspect --json is valid JSON with the right fields"; else bad "inspect --json is valid JSON with the right fields"; fi

# --- corrupted and truncated files: verify exits 1 with a reason
size=$(wc -c <"$T/fig1.mdpm")
cp "$T/fig1.mdpm" "$T/flip.mdpm"
printf '\377' | dd of="$T/flip.mdpm" bs=1 seek=200 conv=notrunc 2>/dev/null
expect 1 "verify flipped byte" "$MDPM" verify "$T/flip.mdpm"
grep -q "checksum" "$T/err" && ok "flipped byte reason" || bad "flipped byte reason"
head -c $((size - 1)) "$T/fig1.mdpm" >"$T/short.mdpm"
expect 1 "verify truncated" "$MDPM" verify "$T/short.mdpm"
grep -q "truncated" "$T/err" && ok "truncated reason" || bad "truncated reason"
expect 1 "verify missing file" "$MDPM" verify "$T/nope.mdpm"
expect 1 "dump refuses a corrupt file" "$MDPM" dump "$T/flip.mdpm" --pairs
echo "not a metric" >"$T/text.mdpm"
expect 1 "verify text file" "$MDPM" verify "$T/text.mdpm"

# --- malformed model: exit 2, file:line:col, no output, existing output untouched
printf 'states: 2\nactions: 1\nT: 0 : 0 : 1 1.0\nT: 0 : 1 : 0 0.5\n' >"$T/bad.mdp"
expect 2 "malformed model" "$MDPM" compile "$T/bad.mdp" -o "$T/new.mdpm"
grep -Eq "^$T/bad.mdp:[0-9]+:[0-9]+: " "$T/err" && ok "file:line:col message" || bad "file:line:col message"
[ -e "$T/new.mdpm" ] && bad "no output for a malformed model" || ok "no output for a malformed model"
cp "$T/fig1.mdpm" "$T/keep.mdpm"
expect 2 "malformed model over an existing file" "$MDPM" compile "$T/bad.mdp" -o "$T/keep.mdpm"
cmp -s "$T/fig1.mdpm" "$T/keep.mdpm" && ok "existing output untouched" || bad "existing output untouched"
expect 1 "missing model file" "$MDPM" compile "$T/none.mdp" -o "$T/new.mdpm"

# --- --solver pi: the file says so; checkpoints are refused
expect 0 "compile --solver pi" "$MDPM" compile "$EX/fig1.mdp" -o "$T/pi.mdpm" --solver pi --quiet
"$MDPM" inspect "$T/pi.mdpm" | grep -q "solver: *policy iteration" && ok "inspect shows policy iteration" || bad "inspect shows policy iteration"
"$MDPM" inspect "$T/fig1.mdpm" | grep -q "solver: *value iteration" && ok "inspect shows value iteration" || bad "inspect shows value iteration"
expect 1 "--solver pi with --checkpoint" "$MDPM" compile "$EX/fig1.mdp" -o "$T/pi2.mdpm" --solver pi --checkpoint "$T/ck" --quiet

# --- full disk and unwritable places
expect 1 "-o /dev/full" "$MDPM" compile "$EX/fig1.mdp" -o /dev/full --quiet
grep -q "No space" "$T/err" && ok "/dev/full reason" || bad "/dev/full reason"
[ -c /dev/full ] && ok "/dev/full still a device" || bad "/dev/full still a device"
expect 1 "-o into a missing directory" "$MDPM" compile "$EX/fig1.mdp" -o "$T/no/such/dir.mdpm" --quiet

# --- GLPK giving up (fault injection: a simplex iteration limit) is an error
# naming the pair, exit 1, no output -- never an abort or GLPK's own output
MDPM_FAULT_LP_ITLIM=1 "$MDPM" compile "$EX/grid.mdp" -o "$T/lp.mdpm" --solver reference --quiet >"$T/out" 2>"$T/err"
st=$?
[ $st -eq 1 ] && ok "GLPK failure exits 1" || bad "GLPK failure exits 1 (got $st)"
grep -q "Kantorovich LP for (r[0-9]c[0-9],[a-z]*)-(r[0-9]c[0-9],[a-z]*) failed" "$T/err" && ok "GLPK failure names the pair" || bad "GLPK failure names the pair"
grep -q "Error detected\|glp_\|obj = " "$T/out" "$T/err" && bad "GLPK printed nothing" || ok "GLPK printed nothing"
[ "$(wc -l <"$T/err")" -eq 1 ] && ok "one line of error" || bad "one line of error"
[ -e "$T/lp.mdpm" ] && bad "no output after an LP failure" || ok "no output after an LP failure"

# --- max-iter warns, still writes, records the bound
expect 0 "compile --max-iter 2" "$MDPM" compile "$EX/grid.mdp" -o "$T/mi.mdpm" --max-iter 2
grep -q "warning: --max-iter 2 reached" "$T/err" && ok "max-iter warning" || bad "max-iter warning"
"$MDPM" inspect "$T/mi.mdpm" --json >"$T/out" 2>&1
grep -q '"converged":false' "$T/out" && grep -q '"iterations":2' "$T/out" && ok "max-iter recorded" || bad "max-iter recorded"

# --- precisions: sizes shrink, values agree within the spec's error
for p in f32 u16 u8; do
    expect 0 "compile --precision $p" "$MDPM" compile "$EX/grid.mdp" -o "$T/g_$p.mdpm" --precision $p --quiet --tol 1e-4
done
s32=$(wc -c <"$T/g_f32.mdpm"); s16=$(wc -c <"$T/g_u16.mdpm"); s8=$(wc -c <"$T/g_u8.mdpm")
[ "$s32" -gt "$s16" ] && [ "$s16" -gt "$s8" ] && ok "f32 > u16 > u8 in size ($s32 $s16 $s8)" || bad "sizes $s32 $s16 $s8"
"$MDPM" dump "$T/g_f32.mdpm" --pairs >"$T/p32"
"$MDPM" dump "$T/g_u8.mdpm" --pairs >"$T/p8"
"$MDPM" inspect "$T/g_u8.mdpm" --json >"$T/j8"
err8=$(sed 's/.*"pair_quant_error":\([^,]*\).*/\1/' "$T/j8")
paste "$T/p32" "$T/p8" | awk -F'\t' -v e="$err8" 'NR > 1 { d = $5 - $10; if (d < 0) d = -d; if (d > e * 1.0001 + 1e-6) { print "line " NR ": " d " > " e; exit 1 } }' \
    && ok "u8 within its stated error ($err8)" || bad "u8 within its stated error"

# --- signals: no partial file, exit 130 / 143
for sig in INT TERM; do
    # the reference solver keeps this compile busy for ~20 s
    "$MDPM" compile "$EX/grid8.mdp" -o "$T/sig.mdpm" --quiet --solver reference 2>"$T/err" &
    pid=$!
    sleep 1
    kill -$sig $pid
    wait $pid
    st=$?
    want=130
    [ $sig = TERM ] && want=143
    [ $st -eq $want ] && ok "SIG$sig exits $want" || bad "SIG$sig exits $st, want $want"
    ls "$T" | grep -q '^sig' && bad "SIG$sig leaves no file" || ok "SIG$sig leaves no file"
done

# --- classify / query / export-c: the command-line contract (numbers: tests/ref/check_classify.py)
printf 's1 c\n' >"$T/fig1.demo"
expect 0 "classify fig1" "$MDPM" classify "$T/fig1.mdpm" "$T/fig1.demo" --sigma 0.1 --names
[ "$(head -n 1 "$T/out")" = "$(printf 'state\taction\tp_a\tp_b\tp_c')" ] && ok "classify header" || bad "classify header"
# the paper's point: c demonstrated in s1 generalizes to s2
awk -F'\t' '$1 == "s2" { exit ($2 == "c") ? 0 : 1 }' "$T/out" && ok "c in s1 generalizes to s2" || bad "c in s1 generalizes to s2"
[ "$(wc -l <"$T/out")" -eq 4 ] && ok "classify prints every state" || bad "classify prints every state"
expect 0 "query fig1" "$MDPM" query "$T/fig1.mdpm" "$T/fig1.demo" --sigma 0.1 --names
grep -qx "s3" "$T/out" && ok "query asks about the far state s3" || bad "query asks about the far state s3"
expect 2 "classify --sigma 0" "$MDPM" classify "$T/fig1.mdpm" "$T/fig1.demo" --sigma 0
expect 2 "classify without DEMO" "$MDPM" classify "$T/fig1.mdpm"
expect 1 "classify a corrupt metric" "$MDPM" classify "$T/flip.mdpm" "$T/fig1.demo"
expect 1 "classify a truncated metric" "$MDPM" classify "$T/short.mdpm" "$T/fig1.demo"
printf 's1 c\ns9 a\n' >"$T/bad.demo"
expect 2 "classify a malformed demo" "$MDPM" classify "$T/fig1.mdpm" "$T/bad.demo"
grep -q "^$T/bad.demo:2:1: unknown state 's9'" "$T/err" && ok "demo error position" || bad "demo error position"
expect 2 "query unknown strategy" "$MDPM" query "$T/fig1.mdpm" "$T/fig1.demo" --strategy best
for s in random biased permutation; do
    expect 0 "query --strategy $s" "$MDPM" query "$T/fig1.mdpm" "$T/fig1.demo" --strategy $s --seed 7 --names
    grep -qx "s1" "$T/out" && bad "query $s avoids the demonstrated state" || ok "query $s avoids the demonstrated state"
done
expect 0 "export-c" "$MDPM" export-c "$T/fig1.mdpm"
grep -q "FIG1_LEN $size" "$T/out" && ok "export-c length macro" || bad "export-c length macro"
expect 1 "export-c refuses a corrupt file" "$MDPM" export-c "$T/flip.mdpm"
expect 2 "export-c bad --name" "$MDPM" export-c "$T/fig1.mdpm" --name 9lives

# --- checkpoints: kill -9 mid-compile, resume, get the very same bytes
"$MDPM" gen random --states 50 --actions 10 --seed 2 -o "$T/ck.mdp"
"$MDPM" compile "$T/ck.mdp" -o "$T/ck_whole.mdpm" --quiet
"$MDPM" compile "$T/ck.mdp" -o "$T/ck_res.mdpm" --quiet --checkpoint "$T/ck.state" --checkpoint-every 1 &
pid=$!
i=0
while [ $i -lt 200 ] && [ ! -s "$T/ck.state" ]; do # up to 20 s on a loaded machine
    sleep 0.1
    i=$((i + 1))
done
sleep 0.3
kill -9 $pid 2>/dev/null
wait $pid 2>/dev/null
[ -e "$T/ck_res.mdpm" ] && ok "(compile finished before the kill: resume test is weaker)"
[ -s "$T/ck.state" ] && ok "checkpoint written before the kill" || bad "checkpoint written before the kill"
expect 0 "compile --resume" "$MDPM" compile "$T/ck.mdp" -o "$T/ck_res.mdpm" --quiet --checkpoint "$T/ck.state" --resume
cmp -s "$T/ck_whole.mdpm" "$T/ck_res.mdpm" && ok "resumed file is bit-identical" || bad "resumed file is bit-identical"
[ -e "$T/ck.state" ] && bad "checkpoint removed after success" || ok "checkpoint removed after success"
expect 2 "--resume without --checkpoint" "$MDPM" compile "$T/ck.mdp" -o "$T/x" --resume
for t in 1 3; do
    "$MDPM" compile "$T/ck.mdp" -o "$T/ck_t$t.mdpm" --quiet --threads $t
    cmp -s "$T/ck_whole.mdpm" "$T/ck_t$t.mdpm" && ok "--threads $t bit-identical" || bad "--threads $t bit-identical"
done

# --- a progress line on a terminal (script(1) provides one)
if command -v script >/dev/null 2>&1; then
    script -qec "$MDPM compile $EX/grid.mdp -o $T/tty.mdpm --tol 1e-3" /dev/null >"$T/tty" 2>&1 </dev/null
    grep -q "iteration" "$T/tty" && ok "progress line on a terminal" || bad "progress line on a terminal"
    [ -s "$T/tty.mdpm" ] && ok "compile under a terminal writes" || bad "compile under a terminal writes"
fi

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
