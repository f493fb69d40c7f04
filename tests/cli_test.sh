#!/bin/sh
# SPDX-License-Identifier: MIT
# cli_test.sh -- the `mdpm` command-line contract: help, exit codes, error
# messages, atomic output, signals, and hand-checked numbers on fig1.
# Needs MDPM (the binary) and MDPM_EXAMPLES (the examples folder).
set -u
MDPM=${MDPM:?set MDPM to the mdpm binary}
EX=${MDPM_EXAMPLES:?set MDPM_EXAMPLES}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
PY=/usr/bin/python3
[ -x "$PY" ] || PY=python3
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
for c in compile inspect verify dump classify query score export-c convert gen solve demo experiment; do
    expect 0 "mdpm $c --help" "$MDPM" $c --help
    grep -q "^usage: mdpm $c" "$T/out" || bad "mdpm $c --help prints usage"
done
expect 2 "no command" "$MDPM"
expect 2 "unknown command" "$MDPM" frobnicate
expect 2 "help for an unknown command" "$MDPM" help frobnicate
grep -q "unknown command" "$T/err" && ok "help NAME says unknown command" || bad "help NAME says unknown command"
for c in solve demo experiment; do
    expect 0 "mdpm help $c" "$MDPM" help $c
    grep -q "^usage: mdpm $c " "$T/out" && ok "$c has its own help page" || bad "$c has its own help page"
    expect 2 "$c --bogus" "$MDPM" $c "$EX/fig1.mdp" --bogus
    grep -q "^mdpm $c: unknown option --bogus$" "$T/err" && ok "$c: unknown option --bogus" || bad "$c: unknown option --bogus"
    grep -q "mdpm-exp[: ]\|needs a value" "$T/err" && bad "$c: no mdpm-exp, no 'needs a value'" || ok "$c: no mdpm-exp, no 'needs a value'"
done
expect 2 "compile without args" "$MDPM" compile
grep -q "Try 'mdpm compile --help'" "$T/err" && ok "usage error gives a hint" || bad "usage error gives a hint"
expect 2 "unknown option" "$MDPM" compile "$EX/fig1.mdp" -o "$T/x" --frob
grep -q "unknown option --frob" "$T/err" && ok "unknown option named" || bad "unknown option named"
expect 2 "non-numeric gamma" "$MDPM" compile "$EX/fig1.mdp" -o "$T/x" --gamma abc
expect 2 "gamma above 1" "$MDPM" compile "$EX/fig1.mdp" -o "$T/x" --gamma 1.5
expect 2 "weights above 1" "$MDPM" compile "$EX/fig1.mdp" -o "$T/x" --ground-weight 0.7 --reward-weight 0.4
expect 2 "bad precision" "$MDPM" compile "$EX/fig1.mdp" -o "$T/x" --precision f16
expect 2 "dump needs a mode" "$MDPM" dump "$T/x"
[ -e "$T/x" ] && bad "no output after usage errors" || ok "no output after usage errors"

# --- every help page (every command 'mdpm --help' lists): exit 0, an
# "Exit status:" section, one Example line that runs verbatim (in a folder
# with the README's examples/, after compile's example made grid.mdpm), and
# docs/cli.md names the command and every long option the page names
DOCS=$EX/../docs/cli.md
cmds=$("$MDPM" --help | awk '/^Commands:/ { on = 1; next } on && /^  [a-z]/ { print $1 } on && /^$/ { on = 0 }')
[ "$(echo $cmds | wc -w)" -ge 13 ] && ok "mdpm --help lists the commands ($(echo $cmds))" || bad "mdpm --help lists the commands"
"$MDPM" --help | grep -q "defaults" && "$MDPM" --help | grep -q "model (table1" && ok "mdpm --help names experiment defaults and model" || bad "mdpm --help names experiment defaults and model"
mkdir "$T/hx"
ln -s "$EX" "$T/hx/examples"
for c in "" compile $(echo "$cmds" | grep -vx compile); do
    name=${c:-"--help"}
    if [ -n "$c" ]; then "$MDPM" "$c" --help >"$T/help" 2>"$T/err"; else "$MDPM" --help >"$T/help" 2>"$T/err"; fi
    st=$?
    [ $st -eq 0 ] && [ ! -s "$T/err" ] && ok "mdpm $name --help: exit 0" || bad "mdpm $name --help: exit 0 (got $st)"
    grep -q "^Exit status: " "$T/help" && ok "mdpm $name --help: an Exit status section" || bad "mdpm $name --help: an Exit status section"
    ex=$(sed -n 's/^Example: //p' "$T/help")
    if [ "$(sed -n '/^Example: /p' "$T/help" | wc -l)" -eq 1 ]; then
        line=$(printf '%s\n' "$ex" | sed 's/^mdpm /"$MDPM" /; s/| mdpm /| "$MDPM" /g')
        (cd "$T/hx" && MDPM="$MDPM" sh -c "$line") >"$T/out" 2>"$T/err"
        st=$?
        [ $st -eq 0 ] && [ -s "$T/out" -o -n "$(ls -t "$T/hx" | head -n 1)" ] && ok "mdpm $name --help: its example runs ($ex)" || bad "mdpm $name --help: its example runs ($ex: exit $st)"
    else
        bad "mdpm $name --help: one Example line"
    fi
    [ -z "$c" ] && continue
    grep -qF "mdpm $c " "$DOCS" && ok "docs/cli.md describes $c" || bad "docs/cli.md describes $c"
    missing=
    for f in $(grep -o -- '--[a-z][a-z0-9-]*' "$T/help" | sort -u); do
        grep -qE -- "$f([^a-z0-9-]|\$)" "$DOCS" || missing="$missing $f"
    done
    [ -z "$missing" ] && ok "docs/cli.md has every option of $c" || bad "docs/cli.md has every option of $c (missing:$missing)"
done

# --- claims that must be true (issue 24)
# solve --layout: '*' at the absorbing goal (every action optimal), an arrow elsewhere
expect 0 "solve --layout" "$MDPM" solve "$EX/grid.mdp" --layout 4x4
[ "$(tail -n 1 "$T/out" | awk '{ print $4 }')" = "*" ] && [ "$(grep -o '\*' "$T/out" | wc -l)" -eq 1 ] \
    && ok "solve --layout: '*' only at the goal" || bad "solve --layout: '*' only at the goal ($(cat "$T/out"))"
# one rule for gamma: demo, like solve, labels at the model's discount; a
# model without rewards is solved for a drawn reward, and stderr says so
printf 'states: 3\nactions: 2\ndiscount: 0.5\nT: * uniform\n' >"$T/norew.mdp"
for c in demo solve; do
    if [ $c = demo ]; then expect 0 "$c of a model without rewards" "$MDPM" demo "$T/norew.mdp" --count 2
    else expect 0 "$c of a model without rewards" "$MDPM" solve "$T/norew.mdp"; fi
    grep -q "gamma 0.5 (the model's discount)" "$T/err" && grep -q "has no rewards (every R is 0): solving for a drawn reward" "$T/err" \
        && ok "$c: the model's discount, the drawn reward said" || bad "$c: the model's discount, the drawn reward said ($(cat "$T/err"))"
    grep -q "^# reward drawn: uniform, seed 1 (the model has none)$" "$T/out" && ok "$c: the output's header names the drawn reward" \
        || bad "$c: the output's header names the drawn reward"
    if [ $c = demo ]; then "$MDPM" demo "$T/norew.mdp" --count 2 --json --reward goal --seed 3 >"$T/out" 2>/dev/null
    else "$MDPM" solve "$T/norew.mdp" --json --reward goal --seed 3 >"$T/out" 2>/dev/null; fi
    "$PY" -c 'import json, sys; assert json.load(open(sys.argv[1]))["reward"] == {"drawn": "goal", "seed": 3}' "$T/out" \
        && ok "$c --json: the drawn reward" || bad "$c --json: the drawn reward"
done
for c in "demo --count 2" solve; do
    # shellcheck disable=SC2086
    "$MDPM" $c "$EX/grid.mdp" --json >"$T/out" 2>/dev/null
    "$PY" -c 'import json, sys; assert json.load(open(sys.argv[1]))["reward"] == "model"' "$T/out" && ! "$MDPM" $c "$EX/grid.mdp" 2>/dev/null | grep -q "reward drawn" \
        && ok "$c: the model's reward, nothing said drawn" || bad "$c: the model's reward, nothing said drawn"
done
# --version: the formats it reads and writes (formats/mdpm-metric.md)
"$MDPM" --version >"$T/out" 2>&1
grep -qx "mdpm [0-9.]* (reads metric file formats 1.0-1.3; writes 1.3 with the default learner, compile's default (1.2 for models of more than 1024 states: no goal table); without one 1.1 for a states store or policy iteration (--solver pi, or auto's pick), else 1.0)" "$T/out" \
    && ok "--version names the formats read and written" || bad "--version names the formats read and written ($(cat "$T/out"))"
expect 0 "mdpm help help" "$MDPM" help help
grep -q "^usage: mdpm COMMAND" "$T/out" && [ ! -s "$T/err" ] && ok "help help prints the command list" || bad "help help prints the command list"
# gen's limits are the real ones, with the hint
expect 2 "gen grid 100000x100000" "$MDPM" gen grid --width 100000 --height 100000
grep -q "^mdpm gen: grid: need width, height >= 1, slip in \[0,1\] and width x height <= 23170 cells (states^2 x 4 actions <= 2^31 transition entries); got 100000 x 100000, slip 0$" "$T/err" \
    && grep -q "^Try 'mdpm gen --help'.$" "$T/err" && ok "gen grid: the real limit and the hint" || bad "gen grid: the real limit and the hint"
expect 2 "gen grid 200x200" "$MDPM" gen grid --width 200 --height 200
grep -q "40000 states x 4 actions (the limit: states^2 x actions <= 2^31 transition entries)" "$T/err" && grep -q "^Try " "$T/err" \
    && ok "gen grid 200x200: the limit said" || bad "gen grid 200x200: the limit said"
# one spelling of "unknown option", the same for every command
for c in "compile $EX/fig1.mdp -o $T/x" "convert $T/x" "classify $T/x $T/y" "query $T/x $T/y" "score $T/x $T/y" "gen random" "export-c $T/x" "experiment table1"; do
    expect 2 "${c%% *} --zap" "$MDPM" $c --zap
    [ "$(head -n 1 "$T/err")" = "mdpm ${c%% *}: unknown option --zap" ] && ok "${c%% *}: unknown option --zap, unquoted" || bad "${c%% *}: unknown option --zap, unquoted ($(head -n 1 "$T/err"))"
done
# single-valued options given twice are refused, whatever the spelling
for c in "classify:--sigma 1 --sigma 2" "classify:--alpha=1 --alpha 2" "query:--top 1 --top=2" "compile:-o $T/a --output $T/b" "solve:--gamma 0.5 --gamma 0.6" "gen:--seed 1 --seed 2"; do
    cmd=${c%%:*} args=${c#*:}
    case $cmd in
        classify | query) set -- "$T/fig1.mdpm" "$T/fig1.demo" ;;
        compile | solve) set -- "$EX/fig1.mdp" ;;
        gen) set -- random ;;
    esac
    printf 's1 c\n' >"$T/fig1.demo"
    expect 2 "$cmd $args" "$MDPM" $cmd "$@" $args
    grep -q "^mdpm $cmd: .* given twice$" "$T/err" && [ ! -s "$T/out" ] && [ ! -e "$T/a" ] && [ ! -e "$T/b" ] \
        && ok "$cmd: $args refused as given twice" || bad "$cmd: $args refused as given twice"
done
grep -q "^mdpm gen: --seed given twice$" "$T/err" && ok "the message names the option" || bad "the message names the option"
# mdpm-mpi compile --help offers only what it runs (no --solver pi, no learner)
MPI_BIN=$(dirname "$MDPM")/mpi/mdpm-mpi
if [ -x "$MPI_BIN" ]; then
    "$MPI_BIN" compile --help >"$T/out" 2>&1
    st=$?
    [ $st -eq 0 ] && grep -q "pi does not run over ranks" "$T/out" && ! grep -q "or pi (policy iteration" "$T/out" \
        && grep -q "accepted and ignored" "$T/out" && ok "mdpm-mpi compile --help: no --solver pi offered" || bad "mdpm-mpi compile --help: no --solver pi offered"
    "$MDPM" compile --help | grep -q "or pi (policy iteration" && ok "mdpm compile --help still offers pi" || bad "mdpm compile --help still offers pi"
    # its outputs are checked before MPI starts, as mdpm compile's
    "$MPI_BIN" compile "$EX/grid8.mdp" -o "$T/no/x.mdpm" >"$T/out" 2>"$T/err"
    st=$?
    [ $st -eq 2 ] && [ "$(head -n 1 "$T/err")" = "mdpm-mpi compile: -o $T/no/x.mdpm: directory $T/no: does not exist" ] && [ ! -e "$T/no" ] \
        && ok "mdpm-mpi compile -o into a missing directory: exit 2 before any work" || bad "mdpm-mpi compile -o into a missing directory: exit 2 before any work (exit $st)"
else
    echo "skip (mdpm-mpi not built: its --help is not tested)"
fi

# --- fig1 by hand: d*(s1,s2) = 1 - gamma, the rest 1
expect 0 "compile fig1" "$MDPM" compile "$EX/fig1.mdp" -o "$T/fig1.mdpm" --precision f32 --tol 1e-9 --quiet --gamma 0.9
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

# --- the model's discount: line (fig1 has discount: 0.95) is compile's
# default gamma, said on stderr and recorded; d*(s1,s2) = 1 - gamma = 0.05
expect 0 "compile fig1 without --gamma" "$MDPM" compile "$EX/fig1.mdp" -o "$T/fig1d.mdpm" --precision f32 --tol 1e-9
grep -q "gamma 0.95 from the model's discount" "$T/err" && ok "compile says gamma comes from discount:" || bad "compile says gamma comes from discount:"
"$MDPM" inspect "$T/fig1d.mdpm" >"$T/out" 2>&1
grep -q "^gamma: *0.95$" "$T/out" && ok "inspect shows the discount's gamma" || bad "inspect shows the discount's gamma"
"$MDPM" dump "$T/fig1d.mdpm" --states >"$T/out"
awk -F'\t' '$1 == 0 && $2 == 1 { d = $3 - 0.05; if (d < 0) d = -d; exit d > 1e-6 }' "$T/out" \
    && ok "d*(s1,s2) = 1 - 0.95" || bad "d*(s1,s2) = 1 - 0.95"
grep -v '^discount:' "$EX/fig1.mdp" >"$T/nodisc.mdp"
expect 0 "compile without discount: keeps 0.9" "$MDPM" compile "$T/nodisc.mdp" -o "$T/nd.mdpm" --quiet
"$MDPM" inspect "$T/nd.mdpm" | grep -q "^gamma: *0.9$" && ok "no discount: line, default gamma 0.9" || bad "no discount: line, default gamma 0.9"
grep -q "discount" "$T/err" && bad "no discount message without the line" || ok "no discount message without the line"
# solve: V(s3) = 1/(1-gamma) at the model's 0.95 (20), at --gamma 0.5 (2); without discount: 0.95
"$MDPM" solve "$EX/fig1.mdp" >"$T/out" 2>"$T/err"
awk -F'\t' '$1 == "s3" { d = $2 - 20; if (d < 0) d = -d; exit d > 1e-6 }' "$T/out" && grep -q "model's discount" "$T/err" \
    && ok "solve uses discount: 0.95" || bad "solve uses discount: 0.95"
"$MDPM" solve "$EX/fig1.mdp" --gamma 0.5 >"$T/out" 2>"$T/err"
awk -F'\t' '$1 == "s3" { d = $2 - 2; if (d < 0) d = -d; exit d > 1e-6 }' "$T/out" && ok "solve: --gamma wins" || bad "solve: --gamma wins"
sed 's/^discount: .*/discount: 0.5/' "$EX/fig1.mdp" >"$T/d5.mdp"
"$MDPM" solve "$T/d5.mdp" >"$T/out" 2>"$T/err"
awk -F'\t' '$1 == "s3" { d = $2 - 2; if (d < 0) d = -d; exit d > 1e-6 }' "$T/out" && ok "solve: discount: 0.5 gives V(s3) = 2" || bad "solve: discount: 0.5 gives V(s3) = 2"
sed 's/^discount: .*/discount: 1/' "$EX/fig1.mdp" >"$T/d1.mdp"
expect 2 "solve refuses discount: 1 without --gamma" "$MDPM" solve "$T/d1.mdp"
grep -q "give --gamma" "$T/err" && ok "discount: 1 refusal says what to do" || bad "discount: 1 refusal says what to do"
expect 0 "solve discount: 1 with --gamma" "$MDPM" solve "$T/d1.mdp" --gamma 0.9
"$MDPM" solve "$T/nodisc.mdp" >"$T/out" 2>"$T/err"
awk -F'\t' '$1 == "s3" { d = $2 - 20; if (d < 0) d = -d; exit d > 1e-6 }' "$T/out" && ok "solve: no discount:, default 0.95" || bad "solve: no discount:, default 0.95"

# --- a POMDP through --ignore-observations: refused without the flag (the
# message names it), Q* with it equal to value iteration here, in Python, on
# r(s,a) worked by hand in tests/test_model.c (r(a,go) 8.8, r(b,go) 1.63,
# r(a,stay) 4.35, r(b,stay) 1; go: a->b, b->a .7 / b .3; stay stays)
PO="$MDPM_TEST_DATA/models/obs_rewards.POMDP"
for c in solve "demo --count 1" "compile -o $T/po.mdpm"; do
    expect 2 "$c refuses a POMDP" "$MDPM" $c "$PO"
    grep -q -- "--ignore-observations" "$T/err" && ok "$c: the refusal names the flag" || bad "$c: the refusal names the flag"
done
expect 0 "compile --ignore-observations" "$MDPM" compile "$PO" -o "$T/po.mdpm" --ignore-observations --quiet
expect 0 "demo --ignore-observations" "$MDPM" demo "$PO" --count 1 --ignore-observations
expect 0 "solve --ignore-observations" "$MDPM" solve "$PO" --ignore-observations --gamma 0.95
python3 - "$T/out" <<'PY' && ok "POMDP Q* matches value iteration on the hand-worked rewards" || bad "POMDP Q* matches value iteration on the hand-worked rewards"
import sys
r = {("a", "go"): 8.8, ("b", "go"): 1.63, ("a", "stay"): 4.35, ("b", "stay"): 1.0}
P = {("a", "go"): {"b": 1.0}, ("b", "go"): {"a": 0.7, "b": 0.3}, ("a", "stay"): {"a": 1.0}, ("b", "stay"): {"b": 1.0}}
V = {"a": 0.0, "b": 0.0}
for _ in range(3000):
    Q = {k: r[k] + 0.95 * sum(p * V[t] for t, p in P[k].items()) for k in r}
    V = {s: max(Q[(s, "go")], Q[(s, "stay")]) for s in V}
rows = [l.split("\t") for l in open(sys.argv[1]).read().splitlines()]
assert rows[0][:4] == ["state", "V", "Q_go", "Q_stay"], rows[0]
for row in rows[1:]:
    for a, v in (("go", row[2]), ("stay", row[3])):
        want = Q[(row[0], a)]
        assert abs(float(v) - want) <= 1e-7 * abs(want), (row, a, want)
PY
expect 0 "experiment model --ignore-observations" "$MDPM" experiment model --model "$PO" --ignore-observations --quick --trials 1 --quiet --no-plot --out "$T/poxp"

# --- a model where a metric is expected says so
expect 1 "inspect a model" "$MDPM" inspect "$EX/fig1.mdp"
grep -q "fig1.mdp is not a metric file (looks like a Cassandra model)" "$T/err" && ok "model as metric named" || bad "model as metric named"

# --- nothing a user gave is destroyed: -o (and --checkpoint) naming an input
cp "$EX/fig1.mdp" "$T/in.mdp"
cp "$T/in.mdp" "$T/in.orig"
ln -s "$T/in.mdp" "$T/sym.mdp"
ln "$T/in.mdp" "$T/hard.mdp"
cp "$T/fig1.mdpm" "$T/m.mdpm"
cp "$T/m.mdpm" "$T/m.orig"
printf 's1 s2 0.5\n' >"$T/g.txt"
cp "$T/g.txt" "$T/g.orig"
same() { # same NAME CMD...: exit 2, both paths named, inputs untouched
    name=$1
    shift
    expect 2 "$name" "$@"
    [ "$(wc -l <"$T/err")" -eq 1 ] && grep -q "is the same file as" "$T/err" && ok "$name: one line naming both" || bad "$name: one line naming both"
    cmp -s "$T/in.mdp" "$T/in.orig" && cmp -s "$T/m.mdpm" "$T/m.orig" && cmp -s "$T/g.txt" "$T/g.orig" \
        && ok "$name: inputs untouched" || bad "$name: inputs untouched"
}
same "compile -o MODEL" "$MDPM" compile "$T/in.mdp" -o "$T/in.mdp"
(cd "$T" && same "compile -o ./MODEL" "$MDPM" compile in.mdp -o ./in.mdp)
same "compile -o symlink to MODEL" "$MDPM" compile "$T/in.mdp" -o "$T/sym.mdp"
same "compile -o hard link to MODEL" "$MDPM" compile "$T/hard.mdp" -o "$T/in.mdp"
same "compile -o GROUND" "$MDPM" compile "$T/in.mdp" -o "$T/g.txt" --ground "$T/g.txt"
same "compile --checkpoint MODEL" "$MDPM" compile "$T/in.mdp" -o "$T/new.mdpm" --checkpoint "$T/sym.mdp"
same "compile --checkpoint OUT" "$MDPM" compile "$T/in.mdp" -o "$T/new.mdpm" --checkpoint "$T/./new.mdpm"
same "export-c -o METRIC" "$MDPM" export-c "$T/m.mdpm" -o "$T/m.mdpm"
(cd "$T" && same "export-c -o ../ METRIC" "$MDPM" export-c m.mdpm -o "../$(basename "$T")/m.mdpm")
[ -e "$T/new.mdpm" ] && bad "no output when refused" || ok "no output when refused"
mkdir "$T/xo"
cp "$T/in.mdp" "$T/xo/model.csv"
cp "$T/in.mdp" "$T/in.orig"
expect 2 "experiment model: an output is the model" "$MDPM" experiment model --model "$T/xo/model.csv" --out "$T/xo" --quick --quiet
cmp -s "$T/xo/model.csv" "$T/in.orig" && ok "experiment: model untouched" || bad "experiment: model untouched"

# --- experiment: never into the current directory by default; no gnuplot
mkdir "$T/cwd" "$T/bin"
ln -s "$(command -v sh)" "$T/bin/sh"
(cd "$T/cwd" && PATH="$T/bin" "$MDPM" experiment table1 --quick --trials 2 --quiet >"$T/out" 2>"$T/err")
st=$?
[ $st -eq 0 ] && ok "experiment table1 --quick" || bad "experiment table1 --quick (exit $st)"
[ "$(ls "$T/cwd")" = "mdpm-experiments" ] && [ -s "$T/cwd/mdpm-experiments/table1.csv" ] \
    && ok "default output directory mdpm-experiments/" || bad "default output directory mdpm-experiments/"
[ "$(cat "$T/err")" = "gnuplot not found: CSVs written, plots skipped" ] && ok "one line without gnuplot" || bad "one line without gnuplot"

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

# --- --solver pi: the file says so
expect 0 "compile --solver pi" "$MDPM" compile "$EX/fig1.mdp" -o "$T/pi.mdpm" --solver pi --quiet
"$MDPM" inspect "$T/pi.mdpm" | grep -q "solver: *policy iteration" && ok "inspect shows policy iteration" || bad "inspect shows policy iteration"
"$MDPM" inspect "$T/fig1.mdpm" | grep -q "solver: *value iteration" && ok "inspect shows value iteration" || bad "inspect shows value iteration"

# --- --solver auto, the default (docs/performance.md, "The default solver"):
# pi on a chain whose rows reach 3 to 16 states when value iteration would
# need 100 iterations or more, else fast; the file is the picked solver's,
# byte for byte, and the summary and inspect say which
"$MDPM" compile --help | grep -q -- "--solver S  *auto (default)" && ok "compile --help: auto is the default solver" ||
    bad "compile --help: auto is the default solver"
expect 2 "--solver magic" "$MDPM" compile "$EX/fig1.mdp" -o "$T/x.mdpm" --solver magic
grep -q "must be auto, fast, reference or pi" "$T/err" && ok "--solver names auto among its values" || bad "--solver names auto among its values"
"$MDPM" gen random --states 60 --actions 1 --branch 0.05:0.1 --seed 4 -o "$T/ch60.mdp"     # 3 to 6 successors
"$MDPM" gen random --states 60 --actions 1 --branch 0.017:0.033 --seed 4 -o "$T/ch60n.mdp" # 1 or 2
"$MDPM" compile "$T/ch60.mdp" -o "$T/ch_auto.mdpm" --learner paper 2>"$T/err"
"$MDPM" compile "$T/ch60.mdp" -o "$T/ch_pi.mdpm" --learner paper --solver pi -q
cmp -s "$T/ch_auto.mdpm" "$T/ch_pi.mdpm" && ok "auto on a chain: --solver pi's file" || bad "auto on a chain: --solver pi's file"
grep -q "^mdpm compile: wrote .* 1 action, .*; solver pi (auto); [0-9]* threads*$" "$T/err" && ok "the summary names auto's pick: pi" ||
    bad "the summary names auto's pick: pi ($(cat "$T/err"))"
"$MDPM" inspect "$T/ch_auto.mdpm" | grep -q "solver: *policy iteration (pi: --solver pi, or auto's pick)" &&
    "$MDPM" inspect "$T/ch_auto.mdpm" --json | grep -q '"policy_iteration":true,"solver":"pi"' &&
    ok "inspect names pi for auto's chain" || bad "inspect names pi for auto's chain"
for m in "$EX/fig1.mdp" "$EX/grid8.mdp" "$T/ch60n.mdp" "$T/ch60.mdp --max-iter 0" "$T/ch60.mdp --gamma 0.8" \
    "$T/ch60.mdp --tol 1e-2" "$T/ch60.mdp --gamma 1 --ground-weight 0.1"; do
    # shellcheck disable=SC2086
    "$MDPM" compile $m -o "$T/a_auto.mdpm" 2>"$T/err" &&
        "$MDPM" compile $m -o "$T/a_fast.mdpm" --solver fast -q 2>/dev/null &&
        cmp -s "$T/a_auto.mdpm" "$T/a_fast.mdpm" && grep -q "; solver fast (auto); " "$T/err" &&
        "$MDPM" inspect "$T/a_auto.mdpm" | grep -q "solver: *value iteration (fast: --solver fast, or auto's pick" &&
        "$MDPM" inspect "$T/a_auto.mdpm" --json | grep -q '"solver":"fast-or-reference"' &&
        ok "auto on $(basename "$m"): --solver fast's file, named so" || bad "auto on $(basename "$m"): --solver fast's file, named so"
done
"$MDPM" compile "$EX/fig1.mdp" -o "$T/a_ref.mdpm" --solver reference 2>"$T/err"
grep -q "; solver reference; " "$T/err" && ok "the summary names --solver reference" || bad "the summary names --solver reference"

# --- full disk and unwritable places
expect 1 "-o /dev/full" "$MDPM" compile "$EX/fig1.mdp" -o /dev/full --quiet
grep -q "No space" "$T/err" && ok "/dev/full reason" || bad "/dev/full reason"
[ -c /dev/full ] && ok "/dev/full still a device" || bad "/dev/full still a device"
# an output that cannot be written fails before any work (exit 2, the error
# and the hint, nothing else: no discount note, no progress, no summary)
outerr() { # outerr NAME PATTERN CMD...: exit 2, the two lines, PATTERN in the first
    name=$1 pat=$2
    shift 2
    expect 2 "$name" "$@"
    [ "$(wc -l <"$T/err")" -eq 2 ] && grep -q -- "$pat" "$T/err" && grep -q "^Try 'mdpm .* --help'.$" "$T/err" \
        && ok "$name: said before any work" || bad "$name: said before any work"
}
outerr "-o into a missing directory" "-o $T/no/such/dir.mdpm: directory $T/no/such: does not exist" \
    "$MDPM" compile "$EX/grid8.mdp" -o "$T/no/such/dir.mdpm" --solver reference
outerr "-o /nonexist/x.mdpm" "directory /nonexist: does not exist" "$MDPM" compile "$EX/grid8.mdp" -o /nonexist/x.mdpm
mkdir "$T/odir"
outerr "-o DIR" "-o $T/odir: is a directory" "$MDPM" compile "$EX/grid8.mdp" -o "$T/odir"
outerr "-o DIR/" "is a directory" "$MDPM" compile "$EX/grid8.mdp" -o "$T/odir/"
outerr "-o under a file" "is not a directory" "$MDPM" compile "$EX/grid8.mdp" -o "$T/in.mdp/x.mdpm"
outerr "--checkpoint into a missing directory" "--checkpoint $T/no/ck: directory $T/no: does not exist" \
    "$MDPM" compile "$EX/grid8.mdp" -o "$T/ok.mdpm" --checkpoint "$T/no/ck"
outerr "export-c -o DIR" "-o $T/odir: is a directory" "$MDPM" export-c "$T/fig1.mdpm" -o "$T/odir"
outerr "convert -o missing dir" "does not exist" "$MDPM" convert "$T/fig1.mdpm" -o "$T/no/x" --store pairs
outerr "gen -o missing dir" "does not exist" "$MDPM" gen grid --width 2 --height 2 -o "$T/no/x.mdp"
outerr "classify --svg DIR" "--svg $T/odir: is a directory" "$MDPM" classify "$T/fig1.mdpm" /dev/null --layout 3x1 --svg "$T/odir"
outerr "score --svg missing dir" "does not exist" "$MDPM" score "$EX/grid.mdp" /dev/null --layout 4x4 --svg "$T/no/p.svg"
if [ "$(id -u)" -ne 0 ]; then
    mkdir "$T/ro" && chmod 555 "$T/ro"
    outerr "-o in an unwritable directory" "cannot write in directory" "$MDPM" compile "$EX/grid8.mdp" -o "$T/ro/x.mdpm"
    chmod 755 "$T/ro"
fi
[ -e "$T/no" ] || [ -e "$T/ok.mdpm" ] || [ -n "$(ls -A "$T/odir")" ] && bad "no output when refused up front" || ok "no output when refused up front"
# experiment --out: at most the last component is created, and an
# experiment that is interrupted or writes nothing leaves no empty directory
outerr "experiment --out missing parents" "directory $T/no/dir does not exist (only the last component is created)" \
    "$MDPM" experiment table1 --quick --out "$T/no/dir/xp"
[ -e "$T/no" ] && bad "experiment --out created no parents" || ok "experiment --out created no parents"
outerr "experiment --out a file" "exists and is not a directory" "$MDPM" experiment table1 --quick --out "$T/in.mdp"
expect 2 "experiment unknown NAME with a new --out" "$MDPM" experiment bogus --out "$T/xnew"
[ -e "$T/xnew" ] && bad "no --out directory left by an unknown NAME" || ok "no --out directory left by an unknown NAME"
for sig in INT TERM; do
    "$MDPM" experiment fig4 --quick --jobs 1 --no-plot --quiet --out "$T/xint" 2>"$T/err" &
    pid=$!
    sleep 1
    kill -$sig $pid
    wait $pid
    st=$?
    [ $st -eq 130 ] || [ $st -eq 143 ] && ok "experiment SIG$sig exits $st" || bad "experiment SIG$sig exits $st"
    [ -e "$T/xint" ] && bad "interrupted experiment leaves no empty --out (SIG$sig)" || ok "interrupted experiment leaves no empty --out (SIG$sig)"
done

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
# -q prints nothing, but the progress callback still reads the signal flag:
# the default solver on a slippery 16x16 grid (seconds of work) stops
# within 5 s of SIGTERM, whichever solver pass it is in
"$MDPM" gen grid --width 16 --height 16 --slip 0.2 -o "$T/q16.mdp" 2>"$T/err"
"$MDPM" compile "$T/q16.mdp" -o "$T/sigq.mdpm" -q --threads 1 2>"$T/err" &
pid=$!
sleep 1
kill -TERM $pid
k=0
while kill -0 $pid 2>/dev/null && [ $k -lt 50 ]; do
    sleep 0.1
    k=$((k + 1))
done
if kill -0 $pid 2>/dev/null; then
    kill -9 $pid
    bad "compile -q still running 5 s after SIGTERM"
fi
wait $pid
st=$?
[ $st -eq 143 ] && ok "compile -q: SIGTERM exits 143 (after $((k * 100)) ms)" || bad "compile -q: SIGTERM exits $st, want 143"
ls "$T" | grep -q '^sigq' && bad "compile -q: SIGTERM leaves no file" || ok "compile -q: SIGTERM leaves no file"
# ... and during the set-up before iteration 1 (a slippery 40x40 grid: its LP
# tables take ~5 s here), which reports too: exit 143 within 2 s, no file.
# (Before the set-up reported, the signal waited for iteration 1.)
"$MDPM" gen grid --width 40 --height 40 --slip 0.2 -o "$T/s40.mdp" 2>"$T/err"
"$MDPM" compile "$T/s40.mdp" -o "$T/sigs.mdpm" 2>"$T/err" &
pid=$!
sleep 1.5
kill -TERM $pid
k=0
while kill -0 $pid 2>/dev/null && [ $k -lt 20 ]; do
    sleep 0.1
    k=$((k + 1))
done
if kill -0 $pid 2>/dev/null; then
    kill -9 $pid
    bad "compile still running 2 s after a SIGTERM during set-up"
fi
wait $pid
st=$?
[ $st -eq 143 ] && ok "set-up: SIGTERM exits 143 (after $((k * 100)) ms)" || bad "set-up: SIGTERM exits $st, want 143"
[ -e "$T/sigs.mdpm" ] && bad "set-up: SIGTERM leaves no file" || ok "set-up: SIGTERM leaves no file"
grep -q "^mdpm compile: interrupted by SIGTERM during set-up; .*sigs.mdpm left untouched$" "$T/err" &&
    ok "set-up: the message says during set-up" ||
    echo "note (the signal came after the set-up, or the message changed: the set-up test is weaker): $(cat "$T/err")"

# --- classify / query / export-c: the command-line contract (numbers: tests/ref/check_classify.py)
printf 's1 c\n' >"$T/fig1.demo"
expect 0 "classify fig1" "$MDPM" classify "$T/fig1.mdpm" "$T/fig1.demo" --sigma 0.1 --names
[ "$(head -n 1 "$T/out")" = "$(printf 'state\taction\tp_a\tp_b\tp_c')" ] && ok "classify header" || bad "classify header"
# the paper's point: c demonstrated in s1 generalizes to s2
awk -F'\t' '$1 == "s2" { exit ($2 == "c") ? 0 : 1 }' "$T/out" && ok "c in s1 generalizes to s2" || bad "c in s1 generalizes to s2"
[ "$(wc -l <"$T/out")" -eq 4 ] && ok "classify prints every state" || bad "classify prints every state"
expect 0 "query fig1" "$MDPM" query "$T/fig1.mdpm" "$T/fig1.demo" --sigma 0.1 --names
# s1 is demonstrated and s3 absorbing (every action the same): s2 is the one question
grep -qx "s2" "$T/out" && ok "query asks about s2, not the absorbing s3" || bad "query asks about s2, not the absorbing s3"
expect 0 "query fig1 variance" "$MDPM" query "$T/fig1.mdpm" "$T/fig1.demo" --sigma 0.1 --names --strategy variance
grep -qx "s2" "$T/out" && ok "variance skips the absorbing s3" || bad "variance skips the absorbing s3"
expect 0 "query --top 3" "$MDPM" query "$T/fig1.mdpm" "$T/fig1.demo" --sigma 0.1 --top 3
[ "$(cut -f1 "$T/out" | tr '\n' ' ')" = "1 " ] && ok "query --top lists only eligible states" || bad "query --top lists only eligible states"
for k in 0 99999999999 -1 x; do
    expect 2 "query --top $k" "$MDPM" query "$T/fig1.mdpm" "$T/fig1.demo" --sigma 0.1 --top "$k"
    grep -q "^mdpm query: option '--top' needs a whole number from 1 to 4294967295, got '$k'$" "$T/err" && [ ! -s "$T/out" ] \
        && ok "query --top $k: the bad-number message" || bad "query --top $k: the bad-number message"
done
expect 0 "query an empty demo without --sigma" "$MDPM" query "$T/fig1.mdpm" /dev/null
grep -qx "[01]" "$T/out" && ok "query from nothing asks s1 or s2" || bad "query from nothing asks s1 or s2"
# ties are ties: one sample at a tiny sigma reaches nothing; uniform rows print '?',
# except at the absorbing s3, whose actions are one action in effect (D = 0): its first
expect 0 "classify sigma 0.001" "$MDPM" classify "$T/fig1.mdpm" "$T/fig1.demo" --sigma 0.001
[ "$(cut -f2 "$T/out" | tr '\n' ' ')" = "action 2 ? 0 " ] && ok "uniform rows print ?, one action in effect prints it" || bad "uniform rows print ? ($(cut -f2 "$T/out" | tr '\n' ' '))"
expect 2 "classify --alpha 1e308 refused" "$MDPM" classify "$T/fig1.mdpm" "$T/fig1.demo" --alpha 1e308
grep -q "1e200" "$T/err" && ok "alpha range stated" || bad "alpha range stated"
expect 0 "classify --alpha 1e200" "$MDPM" classify "$T/fig1.mdpm" "$T/fig1.demo" --alpha 1e200
awk -F'\t' 'NR > 1 { s = 0; for (i = 3; i <= NF; i++) s += $i; if (s < 1 - 1e-9 || s > 1 + 1e-9) bad = 1 }
    END { exit bad }' "$T/out" && ok "every row a distribution" || bad "every row a distribution"
# score against an independent count from mdpm solve's optimal sets
"$MDPM" compile "$EX/grid.mdp" -o "$T/grid.mdpm" --quiet
printf 'r0c0 east\nr1c2 south\nr3c0 east\n' >"$T/grid.demo"
"$MDPM" classify "$T/grid.mdpm" "$T/grid.demo" --names >"$T/pol" 2>/dev/null
"$MDPM" solve "$EX/grid.mdp" --gamma 0.95 >"$T/sol" 2>/dev/null
wantsc=$(awk -F'\t' 'FNR == 1 { next } NR == FNR { opt[$1] = "," $NF ","; every[$1] = split($NF, z, ",") == NF - 3; next }
    { n++; h = every[$1] || index(opt[$1], "," $2 ","); c += h; if ($1 != "r0c0" && $1 != "r1c2" && $1 != "r3c0") { u++; cu += h } }
    END { printf "%.9g %.9g", c / n, cu / u }' "$T/sol" "$T/pol")
expect 0 "score" "$MDPM" score "$EX/grid.mdp" "$T/pol" --demo "$T/grid.demo"
got=$(awk -F'\t' 'NR <= 2 { printf "%s%s", (NR > 1 ? " " : ""), $2 }' "$T/out")
[ "$got" = "$wantsc" ] && ok "score = an independent count ($got)" || bad "score $got, want $wantsc"
[ "$(cut -f1 "$T/out" | tr '\n' ' ')" = "all undemonstrated best-constant uniform-random " ] && ok "score lines" || bad "score lines"
expect 0 "score from stdin" sh -c "\"$MDPM\" score \"$EX/grid.mdp\" - <\"$T/pol\""
awk -F'\t' '$1 == "all" { exit ($2 == "'"${wantsc%% *}"'") ? 0 : 1 }' "$T/out" && ok "score - reads stdin" || bad "score - reads stdin"
"$MDPM" gen grid --width 4 --height 4 -o "$T/norew.mdp"
expect 2 "score a model without rewards" "$MDPM" score "$T/norew.mdp" "$T/pol"
grep -q "no rewards" "$T/err" && ok "no rewards said" || bad "no rewards said"
printf 'state\taction\nr0c0\tjump\n' >"$T/badpol"
expect 2 "score a malformed policy" "$MDPM" score "$EX/grid.mdp" "$T/badpol"
grep -q "badpol:2:6: unknown action 'jump'" "$T/err" && ok "policy error position" || bad "policy error position"
# experiment model --demo against the independent path compile + classify + score,
# same metric (f32 file, the same --gamma) and sigma; auto, fixed, and a
# one-sample demonstration at a tiny sigma (its '?' ties are not correct)
"$MDPM" compile "$EX/grid.mdp" -o "$T/g32.mdpm" --precision f32 --gamma 0.9 --quiet
"$MDPM" demo "$EX/grid.mdp" --count 6 --seed 5 >"$T/xd1" 2>/dev/null
printf 'r0c0 east\n' >"$T/xd2"
for c in "xd1 auto" "xd1 0.3" "$T/grid.demo 0.05" "xd2 0.001"; do
    dm=${c% *} sg=${c#* }
    case $dm in /*) ;; *) dm=$T/$dm ;; esac
    expect 0 "experiment model --demo $(basename "$dm") --sigma $sg" "$MDPM" experiment model --model "$EX/grid.mdp" \
        --demo "$dm" --sigma "$sg" --gamma 0.9 --out "$T/xdo" --quiet
    xp=$(awk -F'\t' '{ print $2, $4, $6 }' "$T/out")
    "$MDPM" classify "$T/g32.mdpm" "$dm" --sigma "$sg" 2>"$T/cerr" | "$MDPM" score "$EX/grid.mdp" - --demo "$dm" >"$T/sc" 2>/dev/null
    want=$(awk -F'\t' 'NR <= 2 { printf "%s%.4f", (NR > 1 ? " " : ""), 100 * $2 }' "$T/sc")
    [ "${xp% *}" = "$want" ] && ok "experiment --demo = classify | score ($want)" || bad "experiment --demo ${xp% *}, classify | score $want"
    if [ "$sg" = auto ]; then
        csg=$(sed -n 's/.*sigma auto = \([^ ]*\) .*/\1/p' "$T/cerr")
        [ "${xp##* }" = "$csg" ] && ok "experiment --demo: classify's sigma auto ($csg)" || bad "experiment --demo sigma ${xp##* }, classify's $csg"
    fi
    [ -s "$T/xdo/model_demo.csv" ] && [ "$(ls "$T/xdo")" = model_demo.csv ] && ok "experiment --demo writes model_demo.csv alone" || bad "experiment --demo writes model_demo.csv alone"
done
# ... and with no --gamma and no --sigma: the model's discount (not the 0.95
# labels or the 0.9 metric default) for the metric and the labels, and the
# default learner of compile + classify; the TSV names it.  near-far.mdp's
# optimal action at s1 is l at its discount 0.5 but r at 0.95 (a near
# reward 1 or a far reward 3), so labels at 0.95 score its demonstration
# 66.7 %, not classify | score's 50 %.
sed 's/^discount: 0.95/discount: 0.8/' "$EX/grid.mdp" >"$T/g80.mdp"
cat >"$T/near-far.mdp" <<'EOF'
discount: 0.5
values: reward
states: s0 s1 s2 s3 s4 s5
actions: l r
T: * : s0 : s0 1
T: * : s5 : s5 1
T: l : s1 : s0 1
T: l : s2 : s1 1
T: l : s3 : s2 1
T: l : s4 : s3 1
T: r : s1 : s2 1
T: r : s2 : s3 1
T: r : s3 : s4 1
T: r : s4 : s5 1
R: * : s0 : * : * 1
R: * : s5 : * : * 3
EOF
printf 's1 l\ns4 r\n' >"$T/nfd"
for c in "g80 xd1" "g80 grid.demo" "g80 xd2" "near-far nfd"; do
    md=$T/${c% *}.mdp dm=$T/${c#* }
    "$MDPM" compile "$md" -o "$T/xdm.mdpm" --precision f32 --quiet
    expect 0 "experiment model --demo ${c#* } on ${c% *}, the defaults" "$MDPM" experiment model --model "$md" \
        --demo "$dm" --out "$T/xdd" --quiet
    xp=$(awk -F'\t' '{ print $2, $4 }' "$T/out") xl=$(awk -F'\t' '{ print $12 }' "$T/out")
    "$MDPM" classify "$T/xdm.mdpm" "$dm" 2>"$T/cerr" | "$MDPM" score "$md" - --demo "$dm" >"$T/sc" 2>/dev/null
    want=$(awk -F'\t' 'NR <= 2 { printf "%s%.4f", (NR > 1 ? " " : ""), 100 * $2 }' "$T/sc")
    [ "$xp" = "$want" ] && ok "experiment --demo defaults = classify | score ($want)" || bad "experiment --demo defaults $xp, classify | score $want"
    cl=$(sed -n 's/^mdpm classify: learner = \([a-z]*\).*/\1/p' "$T/cerr")
    [ "$xl" = "$cl" ] && ok "experiment --demo: classify's learner ($cl)" || bad "experiment --demo learner '$xl', classify's '$cl'"
done
printf 'r0c0 east\nr9c9 west\n' >"$T/xbad"
expect 2 "experiment model --demo with an unknown state" "$MDPM" experiment model --model "$EX/grid.mdp" --demo "$T/xbad" --out "$T/xdbad" --quiet
grep -q "xbad:2:1: " "$T/err" && ok "unknown state at file:line:col" || bad "unknown state at file:line:col"
[ -z "$(ls -A "$T/xdbad" 2>/dev/null)" ] && [ ! -s "$T/out" ] && ok "no output files on a bad demonstration" || bad "no output files on a bad demonstration"
expect 2 "experiment --demo needs model" "$MDPM" experiment table1 --demo "$T/xd1" --quiet
expect 2 "experiment model --demo, no rewards" "$MDPM" experiment model --model "$T/norew.mdp" --demo "$T/xd1" --out "$T/xdnr" --quiet
# the picture: arrows, demonstrated cells in brackets, SVG written atomically
expect 0 "classify --layout" "$MDPM" classify "$T/grid.mdpm" "$T/grid.demo" --layout 4x4 --svg "$T/p.svg"
[ "$(wc -l <"$T/out")" -eq 4 ] && [ "$(grep -o '\[' "$T/out" | wc -l)" -eq 3 ] && ok "layout: 4 rows, 3 demonstrated" || bad "layout: 4 rows, 3 demonstrated"
head -c 5 "$T/p.svg" | grep -q "<?xml" && [ "$(grep -c '<rect' "$T/p.svg")" -eq 16 ] && ok "svg: 16 cells" || bad "svg: 16 cells"
expect 2 "layout too small" "$MDPM" classify "$T/grid.mdpm" "$T/grid.demo" --layout 3x3
grep -q "^mdpm classify: --layout 3x3 has 9 cells, but the metric has 16 states$" "$T/err" && ok "layout too small: the counts" || bad "layout too small: the counts"
"$MDPM" gen grid --width 11 --height 2 -o "$T/g22.mdp"
for c in solve "score:$T/pol"; do
    expect 2 "$c --layout 5x5 on 22 states" "$MDPM" ${c%%:*} "$T/g22.mdp" $(case $c in score:*) echo "${c#*:}" ;; esac) --layout 5x5
    grep -q "^mdpm ${c%%:*}: --layout 5x5 has 25 cells, but the model has 22 states$" "$T/err" && [ ! -s "$T/out" ] \
        && ok "${c%%:*} --layout 5x5 on 22 states: the counts, nothing printed" || bad "${c%%:*} --layout 5x5 on 22 states: the counts, nothing printed"
done
expect 2 "classify --layout 8x3 on 16 states" "$MDPM" classify "$T/grid.mdpm" "$T/grid.demo" --layout 8x3
# the layout is checked before the solve (no "solved" line)
expect 2 "solve --layout 4x4x" "$MDPM" solve "$EX/grid.mdp" --layout 4x4x
grep -q "solved" "$T/err" && bad "solve --layout checked before the solve" || ok "solve --layout checked before the solve"
expect 2 "solve --layout 5x5 on 16 states" "$MDPM" solve "$EX/grid.mdp" --layout 5x5
grep -q "solved" "$T/err" && bad "solve --layout counts checked before the solve" || ok "solve --layout counts checked before the solve"
expect 0 "score --layout" "$MDPM" score "$EX/grid.mdp" "$T/pol" --layout 4x4
expect 0 "solve --layout" "$MDPM" solve "$EX/grid.mdp" --layout 4x4
[ "$(sed -n 4p "$T/out")" = " $(printf '\342\206\222')  $(printf '\342\206\222')  $(printf '\342\206\222')  * " ] && ok "solve --layout: the last row goes right to the goal" || bad "solve --layout: the last row goes right to the goal"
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
# keywords and reserved names would not compile: refused, nothing written
for n in int _Bool while _Static_assert restrict _x __y _Z; do
    expect 2 "export-c --name $n refused" "$MDPM" export-c "$T/fig1.mdpm" --name $n -o "$T/kw.h"
    grep -q "^mdpm export-c: --name must be a C identifier that is not a keyword or reserved, got '$n'" "$T/err" && [ ! -e "$T/kw.h" ] \
        && ok "export-c --name $n: said, nothing written" || bad "export-c --name $n: said, nothing written"
done
# a header: included from two translation units (and twice in one) it
# compiles without a warning and links; the array opens with the runtime
cp "$T/fig1.mdpm" "$T/int.mdpm"
expect 0 "export-c of int.mdpm (default name)" "$MDPM" export-c "$T/int.mdpm" -o "$T/int_metric.h"
grep -q "^} m_int MDPM_EXPORT_UNUSED = {{" "$T/int_metric.h" && ok "export-c: a keyword base name becomes m_int" || bad "export-c: a keyword base name becomes m_int"
expect 0 "export-c --name fig1 -o" "$MDPM" export-c "$T/fig1.mdpm" --name fig1 -o "$T/fig1_metric.h"
CC=${CC:-cc}
rtlib=$(find "$(dirname "$MDPM")/../lib/rt" -name 'libmdpm_rt.a' 2>/dev/null | head -n 1)
if command -v "$CC" >/dev/null 2>&1 && [ -n "$rtlib" ]; then
    mkdir "$T/tu"
    cat >"$T/tu/a.c" <<'C'
#include "fig1_metric.h"
#include "fig1_metric.h"
#include "int_metric.h"
int first_byte(void) { return fig1.bytes[0]; }
C
    cat >"$T/tu/b.c" <<'C'
#include <stdint.h>
#include "mdpm/mdpm_rt.h"
#include "fig1_metric.h"
int first_byte(void);
int main(void)
{
    mdpm_rt_metric m;
    if (first_byte() != fig1.bytes[0] || sizeof fig1.bytes != FIG1_LEN || (uintptr_t)fig1.bytes % 8)
        return 1;
    return mdpm_rt_open(&m, fig1.bytes, FIG1_LEN) == 0 && m.n_states == 3 ? 0 : 2;
}
C
    # the runtime's real type (mdpm_rt.h: the open function's symbol names it)
    rtdef=
    nm "$rtlib" 2>/dev/null | grep -q "T mdpm_rt_open_f64" && rtdef=-DMDPM_RT_DOUBLE=1
    # an instrumented runtime (scripts/sanitize.sh) links only with its sanitizers
    nm "$rtlib" 2>/dev/null | grep -q "__asan_" && rtdef="$rtdef -fsanitize=address,undefined"
    if "$CC" -std=c99 -Wall -Wextra -pedantic -Werror $rtdef -I"$T" -I"$EX/../include" \
            -o "$T/tu/two" "$T/tu/a.c" "$T/tu/b.c" "$rtlib" >"$T/err" 2>&1 && "$T/tu/two"; then
        ok "export-c header: two translation units compile (-Wall -Werror), link and open"
    else
        bad "export-c header: two translation units compile (-Wall -Werror), link and open"
    fi
else
    echo "skip (no C compiler or no libmdpm_rt.a: the two-translation-unit test did not run)"
fi

# plurals: one state, one action, one iteration
printf 'states: 1\nactions: go\nT: go : 0 : 0 1.0\nR: go : 0 : * : * 1\n' >"$T/one.mdp"
expect 0 "compile a one-state model" "$MDPM" compile "$T/one.mdp" -o "$T/one.mdpm"
grep -q "wrote .*: 1 state, 1 action, [0-9]* iteration" "$T/err" && ! grep -q "1 states\|1 actions\|1 iterations\|1 LPs" "$T/err" \
    && ok "compile summary: singular for one" || bad "compile summary: singular for one ($(tail -n 1 "$T/err"))"
"$MDPM" inspect "$T/one.mdpm" >"$T/out"
grep -q "^model: *1 state, 1 action, 1 state-action pair " "$T/out" && ok "inspect: singular for one" || bad "inspect: singular for one"
"$MDPM" verify "$T/one.mdpm" >"$T/out"
grep -q "1 state, 1 action," "$T/out" && ok "verify: singular for one" || bad "verify: singular for one"
"$MDPM" demo "$T/one.mdp" --count 1 >"$T/out" 2>"$T/err"
grep -q "^# mdpm demo .*: 1 state, " "$T/out" && grep -q "solved 1 state x 1 action," "$T/err" && ok "demo and solve: singular for one" || bad "demo and solve: singular for one"
# demo --count above the state count: every state once, with a warning
"$MDPM" gen grid --width 3 --height 3 -o "$T/g9.mdp"
expect 0 "demo --count 100 on 9 states" "$MDPM" demo "$T/g9.mdp" --count 100 --reward goal
[ "$(grep -vc '^#' "$T/out")" -eq 9 ] && grep -q "^mdpm demo: warning: --count 100 is more than the model's 9 states: each is demonstrated once$" "$T/err" \
    && ok "demo --count 100: 9 samples and a warning" || bad "demo --count 100: 9 samples and a warning"
"$MDPM" demo "$T/g9.mdp" --count 9 --reward goal >/dev/null 2>"$T/err"
grep -q warning "$T/err" && bad "demo --count 9: no warning" || ok "demo --count 9: no warning"
# --layout: actions that would share a first letter get distinct glyphs and a legend
sed -e 's/north/grab/g; s/south/give/g' "$EX/grid.mdp" >"$T/gg.mdp"
expect 0 "solve --layout, grab and give" "$MDPM" solve "$T/gg.mdp" --layout 4x4
[ "$(sed -n 5p "$T/out")" = "legend: g grab, i give, $(printf '\342\206\222') east, $(printf '\342\206\220') west" ] && grep -q " i " "$T/out" \
    && ok "layout: grab g, give i, and a legend" || bad "layout: grab g, give i, and a legend ($(sed -n 5p "$T/out"))"
"$MDPM" solve "$EX/grid.mdp" --layout 4x4 >"$T/out" 2>/dev/null
grep -q legend "$T/out" && bad "layout: no legend when glyphs are distinct" || ok "layout: no legend when glyphs are distinct"
# a byte-order mark and bidirectional controls in names are escaped like controls
for cp in "\357\273\277:\\xef\\xbb\\xbf" "\342\200\256:\\xe2\\x80\\xae" "\342\201\246:\\xe2\\x81\\xa6" "\342\201\251:\\xe2\\x81\\xa9" \
    "\342\200\216:\\xe2\\x80\\x8e" "\342\200\217:\\xe2\\x80\\x8f" "\330\234:\\xd8\\x9c" "\342\200\252:\\xe2\\x80\\xaa" "\342\200\255:\\xe2\\x80\\xad"; do
    raw=$(printf "${cp%%:*}") esc=${cp#*:}
    sed "s/r0c0/r0${raw}c0/g" "$EX/grid.mdp" >"$T/bidi.mdp"
    "$MDPM" solve "$T/bidi.mdp" >"$T/out" 2>/dev/null
    printf '%s east\n' "x${raw}y" >"$T/bidi.demo"
    "$MDPM" classify "$T/grid.mdpm" "$T/bidi.demo" >/dev/null 2>"$T/err"
    if grep -qF "r0${esc}c0" "$T/out" && ! grep -qF "$raw" "$T/out" && grep -qF "x${esc}y" "$T/err" && ! grep -qF "$raw" "$T/err"; then
        ok "name with $esc escaped (solve's TSV, a demonstration's message)"
    else
        bad "name with $esc escaped (solve's TSV, a demonstration's message)"
    fi
done

# --- an interrupted compile with a checkpoint says how to continue, and
# the command it prints does (quoted for a shell: the path has a space)
"$MDPM" gen random --states 40 --actions 8 --seed 3 -o "$T/ci.mdp"
"$MDPM" compile "$T/ci.mdp" -o "$T/ci_whole.mdpm" --quiet
"$MDPM" compile "$T/ci.mdp" -o "$T/ci.mdpm" --checkpoint "$T/c k's.state" --checkpoint-every 1 2>"$T/cierr" &
pid=$!
i=0
while [ $i -lt 200 ] && [ ! -s "$T/c k's.state" ]; do
    sleep 0.1
    i=$((i + 1))
done
kill -INT $pid 2>/dev/null
wait $pid
st=$?
if [ $st -eq 130 ]; then
    grep -q "checkpoint .* kept; continue with:" "$T/cierr" && ok "interrupted compile names its checkpoint" || bad "interrupted compile names its checkpoint"
    line=$(grep -A1 "continue with:" "$T/cierr" | tail -n 1 | sed 's/^  mdpm //')
    echo "$line" | grep -q -- "--resume" && ok "the hint has --resume" || bad "the hint has --resume"
    eval "\"\$MDPM\" $line" >/dev/null 2>"$T/err"
    cmp -s "$T/ci_whole.mdpm" "$T/ci.mdpm" && ok "the printed command continues it bit-identically" || bad "the printed command continues it bit-identically"
else
    echo "skip (compile finished before the interrupt: hint not tested)"
fi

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
[ -e "$T/ck_res.mdpm" ] && echo "note (compile finished before the kill: the resume test is weaker)"
[ -s "$T/ck.state" ] && ok "checkpoint written before the kill" || bad "checkpoint written before the kill"
had=$([ -s "$T/ck.state" ] && echo 1)
expect 0 "compile --resume" "$MDPM" compile "$T/ck.mdp" -o "$T/ck_res.mdpm" --checkpoint "$T/ck.state" --resume
cmp -s "$T/ck_whole.mdpm" "$T/ck_res.mdpm" && ok "resumed file is bit-identical" || bad "resumed file is bit-identical"
if [ -n "$had" ]; then
    grep -q "iterations* (resumed after iteration [1-9][0-9]*), " "$T/err" && ok "the summary says it resumed, and after which iteration" ||
        bad "the summary says it resumed, and after which iteration"
fi
[ -e "$T/ck.state" ] && bad "checkpoint removed after success" || ok "checkpoint removed after success"
expect 2 "--resume without --checkpoint" "$MDPM" compile "$T/ck.mdp" -o "$T/x" --resume
# the same with policy iteration on a 1000-state chain (7 passes; a
# checkpoint after each by default, no --checkpoint-every): the killed run
# under --solver auto (the default), which picks pi and its interval, the
# resume with --solver pi, which takes auto's checkpoint as its own
"$MDPM" gen random --states 1000 --actions 1 --branch 0.004:0.006 --seed 1 -o "$T/chain.mdp"
"$MDPM" compile "$T/chain.mdp" -o "$T/chain_whole.mdpm" --solver pi --gamma 0.9 2>"$T/chain_whole.err"
"$MDPM" compile "$T/chain.mdp" -o "$T/chain_res.mdpm" --quiet --gamma 0.9 --checkpoint "$T/chain.state" &
pid=$!
i=0
while [ $i -lt 300 ] && [ ! -s "$T/chain.state" ]; do
    sleep 0.05
    i=$((i + 1))
done
kill -9 $pid 2>/dev/null
wait $pid 2>/dev/null
[ -e "$T/chain_res.mdpm" ] && echo "note (pi compile finished before the kill: the resume test is weaker)"
[ -s "$T/chain.state" ] && ok "auto (pi): checkpoint written before the kill" || bad "auto (pi): checkpoint written before the kill"
expect 0 "compile --solver pi --resume" "$MDPM" compile "$T/chain.mdp" -o "$T/chain_res.mdpm" --solver pi \
    --gamma 0.9 --checkpoint "$T/chain.state" --resume
cmp -s "$T/chain_whole.mdpm" "$T/chain_res.mdpm" && ok "pi: resumed file is bit-identical" || bad "pi: resumed file is bit-identical"
grep -q "(resumed after pass [1-9][0-9]*), " "$T/err" && ok "pi: the summary says after which pass it resumed" ||
    bad "pi: the summary says after which pass it resumed"
grep -q "resumed" "$T/chain_whole.err" && bad "a whole compile does not say resumed" || ok "a whole compile does not say resumed"
# it did resume: fewer LPs than the whole run's (its summary line)
lps() { sed -n 's/.*; \([0-9]*\) LPs solved.*/\1/p' "$1"; }
[ -n "$(lps "$T/err")" ] && [ "$(lps "$T/err")" -lt "$(lps "$T/chain_whole.err")" ] && ok "pi: the resume skipped the passes done" ||
    bad "pi: the resume skipped the passes done ($(lps "$T/err") against $(lps "$T/chain_whole.err") LPs)"
[ -e "$T/chain.state" ] && bad "pi: checkpoint removed after success" || ok "pi: checkpoint removed after success"
for t in 1 3; do
    "$MDPM" compile "$T/ck.mdp" -o "$T/ck_t$t.mdpm" --quiet --threads $t
    cmp -s "$T/ck_whole.mdpm" "$T/ck_t$t.mdpm" && ok "--threads $t bit-identical" || bad "--threads $t bit-identical"
done

# --- the default learner (docs/runtime.md): the learner section, its kernel by hand
"$MDPM" compile "$EX/grid.mdp" -o "$T/lrn.mdpm" 2>"$T/lrn.err"
"$MDPM" compile "$EX/grid.mdp" -o "$T/pap.mdpm" --learner paper -q
grep -q "default learner: the hops kernel" "$T/lrn.err" && ok "compile says which kernel won" || bad "compile says which kernel won"
expect 0 "inspect a learner file" "$MDPM" inspect "$T/lrn.mdpm"
grep -q "format 1.3" "$T/out" && grep -q "^learner: *hops kernel" "$T/out" && grep -q "^goals: *a goal table" "$T/out" && ok "inspect: format 1.3, the learner, its goal table" || bad "inspect: format 1.3, the learner, its goal table"
expect 0 "inspect a --learner paper file" "$MDPM" inspect "$T/pap.mdpm"
grep -q "format 1.0" "$T/out" && grep -q "^learner: *none" "$T/out" && ok "--learner paper: format 1.0, no learner" || bad "--learner paper: format 1.0, no learner"
"$MDPM" dump "$T/lrn.mdpm" --pairs >"$T/lrn.pairs"
"$MDPM" dump "$T/pap.mdpm" --pairs >"$T/pap.pairs"
cmp -s "$T/lrn.pairs" "$T/pap.pairs" && ok "the learner section leaves D as it was" || bad "the learner section leaves D as it was"
expect 0 "classify with the file's learner" "$MDPM" classify "$T/lrn.mdpm" "$EX/grid.demo"
grep -q "learner = \(hops kernel\|goals\)" "$T/err" && grep -q "because\|leave-one-out" "$T/err" && ok "classify says which learner and why" || bad "classify says which learner and why"
# the goal member: a demonstration no single goal explains is still served
# by it here (leave-one-out), and the warning says so in its own terms
printf '0 1\n1 0\n2 1\n5 3\n6 2\n9 0\n10 1\n11 3\n' >"$T/mixed.demo"
expect 0 "classify a demonstration no goal explains" "$MDPM" classify "$T/lrn.mdpm" "$T/mixed.demo"
grep -q "learner = goals" "$T/err" && grep -q "not given their own label by the goal member" "$T/err" \
    && ! grep -q "smaller --sigma" "$T/err" && ok "goal member: its own outvoted warning" \
    || bad "goal member: its own outvoted warning ($(cat "$T/err"))"
# the default query with the goal member: least certain states, scores in [0,1], largest first
expect 0 "query with the goal member" "$MDPM" query "$T/lrn.mdpm" "$EX/grid.demo" --top 4 --names
grep -q "goal member's least certain states" "$T/err" \
    && awk -F'\t' 'NR > 1 && $2 > prev + 1e-12 { bad = 1 } $2 < 0 || $2 > 1 { bad = 1 } { prev = $2 } END { exit bad || NR != 4 }' "$T/out" \
    && ! awk 'NR == FNR { sub(/#.*/, ""); if (NF) shown[$1] = 1; next } ($1 in shown) { found = 1 } END { exit !found }' "$EX/grid.demo" "$T/out" \
    && ok "goal member's query: 4 undemonstrated states, scores in [0,1] falling" \
    || bad "goal member's query ($(cat "$T/out" "$T/err"))"
# the goal member stands down for a kernel asked for by flag
expect 0 "classify --learner hops" "$MDPM" classify "$T/lrn.mdpm" "$EX/grid.demo" --learner hops
grep -q "learner = hops kernel" "$T/err" && ok "--learner hops: the hops kernel, not the goals" || bad "--learner hops: the hops kernel, not the goals"
cp "$T/out" "$T/lrn.pol"
# by hand: on this 4x4 grid every move reaches the four neighbours, so a hop
# distance is the Manhattan distance; nhat_a(x) = sum over samples labelled a
# of exp(-h/sigma) + alpha m (c_a + 1/m) / (c + 1)
sg=$(sed -n 's/.*sigma \([^ ]*\) hops.*/\1/p' "$T/err")
al=$(sed -n 's/.*(alpha \([^)]*\)).*/\1/p' "$T/err")
awk -v sg="$sg" -v al="$al" -v demo="$EX/grid.demo" '
    BEGIN {
        split("north south east west", an, " ")
        for (i = 1; i <= 4; i++) aix[an[i]] = i - 1
        while ((getline ln < demo) > 0) {
            sub(/#.*/, "", ln); if (split(ln, f, " ") < 2) continue
            r = substr(f[1], 2, 1); c = substr(f[1], 4, 1)
            k++; dx[k] = 4 * r + c; da[k] = aix[f[2]]; cnt[da[k]]++; tot++
        }
        bad = 0
        for (x = 0; x < 16; x++) {
            s = 0
            for (a = 0; a < 4; a++) {
                nh[a] = al * 4 * (cnt[a] + 0.25) / (tot + 1)
                for (i = 1; i <= k; i++) if (da[i] == a) {
                    h = (int(x / 4) > int(dx[i] / 4) ? int(x / 4) - int(dx[i] / 4) : int(dx[i] / 4) - int(x / 4)) + \
                        (x % 4 > dx[i] % 4 ? x % 4 - dx[i] % 4 : dx[i] % 4 - x % 4)
                    nh[a] += exp(-h / sg)
                }
                s += nh[a]
            }
            for (a = 0; a < 4; a++) want[x, a] = nh[a] / s
        }
    }
    NR > 1 { for (a = 0; a < 4; a++) { d = $(a + 3) - want[NR - 2, a]; if (d > 1e-9 || d < -1e-9) bad++ } }
    END { exit bad != 0 }' "$T/lrn.pol" && ok "hops kernel: every probability as computed by hand (sigma $sg)" ||
    bad "hops kernel: every probability as computed by hand (sigma $sg)"
"$MDPM" score "$EX/grid.mdp" "$T/lrn.pol" --demo "$EX/grid.demo" >"$T/lrn.sc"
awk -F'\t' '$1 == "undemonstrated" { u = $2 } $1 == "best-constant" { b = $2 } END { exit !(u > b) }' "$T/lrn.sc" &&
    ok "the default learner beats the best constant action on grid.demo" || bad "the default learner beats the best constant action on grid.demo"
# the paper's rule stays exactly reachable: --learner paper on a 1.2 file is a 1.0 file's classify
"$MDPM" classify "$T/lrn.mdpm" "$EX/grid.demo" --learner paper >"$T/p1" 2>/dev/null
"$MDPM" classify "$T/pap.mdpm" "$EX/grid.demo" >"$T/p2" 2>"$T/p2.err"
cmp -s "$T/p1" "$T/p2" && ok "--learner paper = the format 1.0 file's classify" || bad "--learner paper = the format 1.0 file's classify"
grep -q "has no learner section" "$T/p2.err" && ok "a 1.0 file: classify says it uses the paper's rule" || bad "a 1.0 file: classify says it uses the paper's rule"
"$MDPM" classify "$T/lrn.mdpm" "$EX/grid.demo" --sigma 0.3 >"$T/p3" 2>/dev/null
"$MDPM" classify "$T/pap.mdpm" "$EX/grid.demo" --sigma 0.3 >"$T/p4" 2>/dev/null
cmp -s "$T/p3" "$T/p4" && ok "--sigma S: the paper's rule on either file" || bad "--sigma S: the paper's rule on either file"
expect 2 "--learner hops on a file without a learner section" "$MDPM" classify "$T/pap.mdpm" "$EX/grid.demo" --learner hops
grep -q "needs a file with a learner section" "$T/err" && ok "... says why" || bad "... says why"
expect 2 "classify --learner bogus" "$MDPM" classify "$T/lrn.mdpm" "$EX/grid.demo" --learner bogus
expect 2 "compile --learner bogus" "$MDPM" compile "$EX/grid.mdp" -o "$T/x.mdpm" --learner bogus
[ -e "$T/x.mdpm" ] && bad "no output after a usage error" || ok "no output after a usage error"
expect 0 "query with the file's learner" "$MDPM" query "$T/lrn.mdpm" "$EX/grid.demo"
grep -q "learner = goals" "$T/err" && grep -q "least certain state (score" "$T/err" && ok "query says which learner" || bad "query says which learner"
expect 0 "query --strategy eer with the kernel asked for" "$MDPM" query "$T/lrn.mdpm" "$EX/grid.demo" --learner hops
grep -q "learner = hops kernel" "$T/err" && ! grep -q "least certain" "$T/err" && ok "query --learner hops: the kernel's eer" || bad "query --learner hops: the kernel's eer"
# the warnings: a tiny sigma reaches nothing (near-uniform rows); a huge one outvotes
printf 'r0c0 east\n' >"$T/one.demo"
"$MDPM" classify "$T/pap.mdpm" "$T/one.demo" --sigma 0.001 >/dev/null 2>"$T/w1"
grep -q "near-uniform posterior" "$T/w1" && ok "warns about near-uniform rows" || bad "warns about near-uniform rows"
printf 'r0c0 east\nr0c1 south\nr1c0 south\nr1c1 south\n' >"$T/out.demo"
"$MDPM" classify "$T/pap.mdpm" "$T/out.demo" --sigma 1000 >/dev/null 2>"$T/w2"
grep -q "outvoted" "$T/w2" && ok "warns about outvoted demonstrated states" || bad "warns about outvoted demonstrated states"
"$MDPM" classify "$T/lrn.mdpm" "$EX/grid.demo" >/dev/null 2>"$T/w3"
grep -q "warning" "$T/w3" && bad "no warning on the README's demonstration" || ok "no warning on the README's demonstration"

# --- --json: one JSON document on stdout, the same numbers as the text
json_vs() { # json_vs NAME TEXTFILE JSONFILE PYTHON-CHECK (t: text lines, j: the document)
    name=$1
    if "$PY" -c 'import json, sys
t = open(sys.argv[1]).read().splitlines()
j = json.load(open(sys.argv[2]))
exec(sys.argv[3])' "$2" "$3" "$4" 2>"$T/pyerr"; then ok "$name"; else bad "$name: $(tail -n 1 "$T/pyerr")"; fi
}
"$MDPM" classify "$T/lrn.mdpm" "$EX/grid.demo" --names >"$T/c.txt" 2>/dev/null
expect 0 "classify --json" "$MDPM" classify "$T/lrn.mdpm" "$EX/grid.demo" --json
json_vs "classify --json = the TSV" "$T/c.txt" "$T/out" '
assert j["learner"]["kernel"] == "hops" and j["actions"] == ["north", "south", "east", "west"], j["learner"]
assert len(j["states"]) == 16 == len(t) - 1
for row, s in zip(t[1:], j["states"]):
    f = row.split("	")
    assert f[0] == s["state_name"] and (f[1] == "?" and s["action"] is None or f[1] == s["action_name"]), (f, s)
    assert [float(x) for x in f[2:]] == s["p"], (f, s)'
"$MDPM" query "$T/lrn.mdpm" "$EX/grid.demo" --top 3 --names >"$T/q.txt" 2>/dev/null
expect 0 "query --json" "$MDPM" query "$T/lrn.mdpm" "$EX/grid.demo" --top 3 --json
json_vs "query --json = the text" "$T/q.txt" "$T/out" '
assert j["strategy"] == "eer" and len(j["states"]) == 3 == len(t)
for row, s in zip(t, j["states"]):
    f = row.split("	")
    assert f[0] == s["state_name"] and float(f[1]) == float("%.9g" % s["score"]), (f, s)'
"$MDPM" score "$EX/grid.mdp" "$T/lrn.pol" --demo "$EX/grid.demo" >"$T/s.txt" 2>/dev/null
expect 0 "score --json" "$MDPM" score "$EX/grid.mdp" "$T/lrn.pol" --demo "$EX/grid.demo" --json
json_vs "score --json = the text" "$T/s.txt" "$T/out" '
f = dict((l.split("	")[0], l.split("	")[1:]) for l in t)
for k, key in (("all", "all"), ("undemonstrated", "undemonstrated"), ("best-constant", "best_constant"), ("uniform-random", "uniform_random")):
    assert float(f[k][0]) == float("%.9g" % j[key]), (k, f[k], j[key])
assert f["best-constant"][1] == j["best_constant_action_name"] and j["states"] == 16 and j["undemonstrated_states"] == 9'
"$MDPM" solve "$EX/grid.mdp" >"$T/v.txt" 2>/dev/null
expect 0 "solve --json" "$MDPM" solve "$EX/grid.mdp" --json
json_vs "solve --json = the TSV" "$T/v.txt" "$T/out" '
assert j["gamma"] == 0.95 and ["Q_" + a for a in j["actions"]] == t[0].split("	")[2:-1]
for row, s in zip(t[1:], j["states"]):
    f = row.split("	")
    assert f[0] == s["state_name"] and float(f[1]) == s["V"] and [float(x) for x in f[2:-1]] == s["Q"], (f, s)
    assert f[-1] == ",".join(j["actions"][b] for b in s["optimal"]), (f, s)'
"$MDPM" demo "$EX/grid.mdp" --count 6 --seed 4 >"$T/d.txt" 2>/dev/null
expect 0 "demo --json" "$MDPM" demo "$EX/grid.mdp" --count 6 --seed 4 --json
json_vs "demo --json = the text" "$T/d.txt" "$T/out" '
rows = [l.split() for l in t if not l.startswith("#")]
assert len(rows) == 6 and j["seed"] == 4 and j["labels"] == "optimal"
assert rows == [[s["state_name"], s["action_name"]] for s in j["samples"]], (rows, j["samples"])'
"$MDPM" compile "$EX/grid.mdp" -o "$T/dj-s.mdpm" --store states -q
for c in "lrn --states" "lrn --pairs" "dj-s --states" "dj-s --pairs"; do
    "$MDPM" dump "$T/${c% *}.mdpm" ${c#* } >"$T/dj.txt"
    expect 0 "dump ${c#* } --json (${c% *})" "$MDPM" dump "$T/${c% *}.mdpm" ${c#* } --json
    json_vs "dump ${c#* } --json = the TSV (${c% *})" "$T/dj.txt" "$T/out" '
k, m = j["kind"], j["actions"]
assert j["states"] == 16 and m == 4 and len(j["dist"]) == (16 if k == "states" else 64), (k, len(j["dist"]))
rows = [l.split("	") for l in t[1:]]
assert len(rows) == len(j["dist"]) ** 2
for f in rows:
    i, jj = (int(f[0]), int(f[1])) if k == "states" else (int(f[0]) * m + int(f[1]), int(f[2]) * m + int(f[3]))
    assert float(f[-1]) == j["dist"][i][jj], (f, j["dist"][i][jj])'
done
"$MDPM" inspect "$T/lrn.mdpm" >"$T/i.txt"
expect 0 "verify --json" "$MDPM" verify "$T/lrn.mdpm" --json
json_vs "verify --json" "$T/i.txt" "$T/out" '
assert j["valid"] is True and j["states"] == 16 and j["actions"] == 4 and j["store"] == "pairs"
assert ("format %d.%d)" % (j["format_major"], j["format_minor"])) in t[0], t[0]'
expect 1 "verify --json of a corrupt file" "$MDPM" verify "$T/flip.mdpm" --json
[ ! -s "$T/out" ] && grep -q checksum "$T/err" && ok "verify --json: invalid, nothing on stdout, the reason on stderr" || bad "verify --json: invalid, nothing on stdout, the reason on stderr"
expect 2 "classify --json --layout refused" "$MDPM" classify "$T/lrn.mdpm" "$EX/grid.demo" --json --layout 4x4

# --- no input is ever overwritten by --svg or convert's -o; stdin is read once
cp "$EX/grid.mdp" "$T/g.mdp"
cp "$EX/grid.demo" "$T/g.demo"
"$MDPM" compile "$T/g.mdp" -o "$T/g.mdpm" -q
cp "$T/g.mdpm" "$T/g.keep"
"$MDPM" classify "$T/g.mdpm" "$T/g.demo" >"$T/g.pol" 2>/dev/null
cp "$T/g.pol" "$T/g.pol.keep"
ln -sf "$T/g.mdp" "$T/g.link"
ln -f "$T/g.demo" "$T/g.hard"
expect 2 "classify --svg METRIC refused" "$MDPM" classify "$T/g.mdpm" "$T/g.demo" --layout 4x4 --svg "$T/g.mdpm"
cmp -s "$T/g.mdpm" "$T/g.keep" && ok "... the metric intact" || bad "... the metric intact"
expect 2 "classify --svg DEMO (a hard link) refused" "$MDPM" classify "$T/g.mdpm" "$T/g.demo" --layout 4x4 --svg "$T/g.hard"
cmp -s "$T/g.demo" "$EX/grid.demo" && ok "... the demonstration intact" || bad "... the demonstration intact"
expect 2 "score --svg MODEL (a symlink) refused" "$MDPM" score "$T/g.mdp" "$T/g.pol" --layout 4x4 --svg "$T/g.link"
cmp -s "$T/g.mdp" "$EX/grid.mdp" && ok "... the model intact" || bad "... the model intact"
expect 2 "score --svg POLICY (./x) refused" sh -c "cd \"$T\" && \"$MDPM\" score g.mdp g.pol --layout 4x4 --svg ./g.pol"
cmp -s "$T/g.pol" "$T/g.pol.keep" && ok "... the policy intact" || bad "... the policy intact"
expect 2 "convert OUT = IN refused" "$MDPM" convert "$T/g.mdpm" -o "$T/g.mdpm" --store pairs
cmp -s "$T/g.mdpm" "$T/g.keep" && ok "... IN intact" || bad "... IN intact"
expect 2 "convert OUT = --model refused" "$MDPM" convert "$T/g.mdpm" -o "$T/g.link" --store states --model "$T/g.mdp"
cmp -s "$T/g.mdp" "$EX/grid.mdp" && ok "... the model intact" || bad "... the model intact"
expect 2 "classify - - refused" sh -c "\"$MDPM\" classify - - </dev/null"
expect 2 "score MODEL - --demo - refused" sh -c "\"$MDPM\" score \"$T/g.mdp\" - --demo - <\"$T/g.pol\""
# standard input named twice, whichever two arguments name it: refused, exit 2
for c in "score - g.pol --demo -" "score - -" "compile - --ground - -o twice.mdpm" \
    "experiment model --model - --demo - --out twice-xp" "convert - -o twice.mdpm --store states --model -" \
    "query - -"; do
    # shellcheck disable=SC2086
    expect 2 "$c refused" sh -c "cd \"$T\" && \"$MDPM\" $c <g.mdp"
    grep -q "standard input named twice" "$T/err" && ok "... says standard input named twice" || bad "... says standard input named twice"
done
[ ! -e "$T/twice.mdpm" ] && [ ! -e "$T/twice-xp" ] && ok "... no output written" || bad "... no output written"
# an input read as - from a redirected file is an input too: never the output
for c in "classify g.mdpm - --layout 4x4 --svg g.demo <g.demo|g.demo|$EX/grid.demo" \
    "classify - g.demo --layout 4x4 --svg g.mdpm <g.mdpm|g.mdpm|g.keep" \
    "score g.mdp - --layout 4x4 --svg g.pol <g.pol|g.pol|g.pol.keep" \
    "compile - -o g.mdp -q <g.mdp|g.mdp|$EX/grid.mdp" "export-c - -o g.mdpm <g.mdpm|g.mdpm|g.keep" \
    "convert - -o g.mdpm --store states --model g.mdp <g.mdpm|g.mdpm|g.keep"; do
    cmd=${c%%|*} rest=${c#*|}
    expect 2 "$cmd refused" sh -c "cd \"$T\" && \"$MDPM\" $cmd"
    (cd "$T" && cmp -s "${rest%%|*}" "${rest#*|}") && ok "... ${rest%%|*} intact" || bad "... ${rest%%|*} intact"
done

# --- a progress line on a terminal (script(1) provides one)
if command -v script >/dev/null 2>&1; then
    script -qec "$MDPM compile $EX/grid.mdp -o $T/tty.mdpm --tol 1e-3" /dev/null >"$T/tty" 2>&1 </dev/null
    grep -q "iteration" "$T/tty" && ok "progress line on a terminal" || bad "progress line on a terminal"
    grep -q -- "-1\|~?\|bound -" "$T/tty" && bad "no placeholders in the progress line" || ok "no placeholders in the progress line"
    [ -s "$T/tty.mdpm" ] && ok "compile under a terminal writes" || bad "compile under a terminal writes"
fi

# --- the default thread count: MDPM_THREADS, else the CPUs this process may
# use (affinity mask, cgroup v2 quota), reported in the summary; the file is
# the same byte for byte at every count.  A 6x6 grid has pairs enough to
# share out (smaller models run on one thread whatever the default).
"$MDPM" gen grid --width 6 --height 6 -o "$T/th.mdp"
threads_of() { sed -n 's/^mdpm compile: wrote .*; \([0-9]*\) threads*$/\1/p' "$T/err"; }
# cgroup v2 quota of this process, as ceil(quota/period) ("" when none)
cg_quota() {
    p=$(sed -n 's/^0:://p' /proc/self/cgroup 2>/dev/null)
    q=""
    while :; do
        f=/sys/fs/cgroup${p%/}/cpu.max
        if [ -r "$f" ]; then
            c=$(awk '$1 != "max" && $2 > 0 { print int(($1 + $2 - 1) / $2) }' "$f")
            [ -n "$c" ] && { [ -z "$q" ] || [ "$c" -lt "$q" ]; } && q=$c
        fi
        [ -z "$p" ] || [ "$p" = / ] && break
        p=${p%/*}
    done
    echo "$q"
}
"$MDPM" compile "$T/th.mdp" -o "$T/th1.mdpm" --threads 1 2>"$T/err" && [ "$(threads_of)" = 1 ] &&
    ok "--threads 1: the summary says 1 thread" || bad "--threads 1 in the summary: '$(threads_of)'"
grep -q "^mdpm compile: wrote .* without an LP; set-up [0-9]*\.[0-9][0-9] s; solver [a-z]* (auto); 1 thread$" "$T/err" &&
    ok "the summary gives the set-up time" || bad "the summary gives the set-up time: $(tail -n 1 "$T/err")"
MDPM_THREADS=1 "$MDPM" compile "$T/th.mdp" -o "$T/th_env1.mdpm" 2>"$T/err" && [ "$(threads_of)" = 1 ] &&
    ok "MDPM_THREADS=1: 1 thread" || bad "MDPM_THREADS=1: '$(threads_of)' threads"
MDPM_THREADS=3 "$MDPM" compile "$T/th.mdp" -o "$T/th_env3.mdpm" 2>"$T/err" && [ "$(threads_of)" = 3 ] &&
    ok "MDPM_THREADS=3: 3 threads" || bad "MDPM_THREADS=3: '$(threads_of)' threads"
MDPM_THREADS=3 "$MDPM" compile "$T/th.mdp" -o "$T/th_opt2.mdpm" --threads 2 2>"$T/err" && [ "$(threads_of)" = 2 ] &&
    ok "--threads 2 over MDPM_THREADS=3" || bad "--threads 2 over MDPM_THREADS=3: '$(threads_of)'"
for f in th_env1 th_env3 th_opt2; do
    cmp -s "$T/th1.mdpm" "$T/$f.mdpm" && ok "$f.mdpm identical to --threads 1" || bad "$f.mdpm differs"
done
for v in 0 257 two -1 " 2" 2x; do
    MDPM_THREADS=$v "$MDPM" compile "$T/th.mdp" -o "$T/th_bad.mdpm" >"$T/out" 2>"$T/err"
    rc=$?
    [ "$rc" -eq 2 ] && grep -q "^mdpm compile: MDPM_THREADS='$v' is not a thread count: give 1 to 256" "$T/err" &&
        [ ! -e "$T/th_bad.mdpm" ] && ok "MDPM_THREADS='$v' refused (exit 2)" ||
        bad "MDPM_THREADS='$v': exit $rc, $(head -n 1 "$T/err")"
done
MDPM_THREADS=two "$MDPM" experiment table1 --quick --out "$T/xp_bad" >"$T/out" 2>"$T/err"
rc=$?
[ "$rc" -eq 2 ] && grep -q "^mdpm experiment: MDPM_THREADS='two' is not a thread count" "$T/err" && [ ! -e "$T/xp_bad" ] &&
    ok "experiment refuses MDPM_THREADS='two' (exit 2)" || bad "experiment with MDPM_THREADS='two': exit $rc"
MDPM_THREADS=two "$MDPM" compile "$T/th.mdp" -o "$T/th_bad.mdpm" --threads 1 2>"$T/err" &&
    ok "--threads N: MDPM_THREADS not read" || bad "--threads 1 with MDPM_THREADS=two"
if command -v taskset >/dev/null 2>&1; then
    taskset -c 0 "$MDPM" compile "$T/th.mdp" -o "$T/th_aff.mdpm" 2>"$T/err" && [ "$(threads_of)" = 1 ] &&
        ok "taskset -c 0: 1 thread" || bad "taskset -c 0: '$(threads_of)' threads"
    cmp -s "$T/th1.mdpm" "$T/th_aff.mdpm" && ok "taskset -c 0: the same file" || bad "taskset -c 0: another file"
    MDPM_THREADS=2 taskset -c 0 "$MDPM" compile "$T/th.mdp" -o "$T/th_aff2.mdpm" 2>"$T/err" &&
        [ "$(threads_of)" = 2 ] && ok "MDPM_THREADS=2 over taskset -c 0" || bad "MDPM_THREADS=2 under taskset: '$(threads_of)'"
    # the default where this process has 2 CPUs or more (else taskset -c 0
    # above proves nothing): nproc counts the affinity mask, not the quota
    cpus=$(nproc 2>/dev/null || echo 1)
    q=$(cg_quota)
    if [ "$cpus" -ge 2 ] && { [ -z "$q" ] || [ "$q" -ge 2 ]; }; then
        want=$cpus
        [ -n "$q" ] && [ "$q" -lt "$want" ] && want=$q
        [ "$want" -gt 64 ] && want=64
        "$MDPM" compile "$T/th.mdp" -o "$T/th_all.mdpm" 2>"$T/err" && [ "$(threads_of)" = "$want" ] &&
            ok "default: $want threads (nproc $cpus, cgroup quota ${q:-none})" ||
            bad "default: '$(threads_of)' threads, want $want (nproc $cpus, cgroup quota ${q:-none})"
    else
        echo "skip the default's count with 2 CPUs or more (nproc $cpus, cgroup quota ${q:-none})"
    fi
else
    echo "skip taskset (util-linux not installed)"
fi

# --- --memory-limit: a compile that cannot fit fails before its iterations
# with the sizes in the message (a 20x20 grid holds ~6 MiB when set-up
# begins and needs >= 24 MiB more: 16 bytes per LP and three n^2 matrices),
# leaves no file, and one that fits is the same byte for byte.
"$MDPM" gen grid --width 20 --height 20 --slip 0.2 -o "$T/mem.mdp"
expect 1 "--memory-limit 25M: cannot fit" "$MDPM" compile "$T/mem.mdp" -o "$T/mem_small.mdpm" -q --memory-limit 25M
grep -q "not enough memory: the compile needs at least .* GiB more than the .* GiB it holds, and its limit is 0.0244 GiB" "$T/err" &&
    ok "--memory-limit 25M: the message gives the sizes" || bad "--memory-limit 25M: the message gives the sizes"
[ -e "$T/mem_small.mdpm" ] && bad "--memory-limit 25M: no output file" || ok "--memory-limit 25M: no output file"
expect 1 "--memory-limit 1K: not even the model" "$MDPM" compile "$T/mem.mdp" -o "$T/mem_small.mdpm" -q --memory-limit 1K
grep -q "out of memory" "$T/err" && ok "--memory-limit 1K says out of memory" || bad "--memory-limit 1K says out of memory"
expect 0 "--memory-limit 1G" "$MDPM" compile "$T/mem.mdp" -o "$T/mem_1g.mdpm" -q --memory-limit 1G
expect 0 "--memory-limit none" "$MDPM" compile "$T/mem.mdp" -o "$T/mem_none.mdpm" -q --memory-limit none
cmp -s "$T/mem_1g.mdpm" "$T/mem_none.mdpm" && ok "--memory-limit: the same file" || bad "--memory-limit: the same file"
for v in 0 1.5G 12x G -1 99999999999999999999T; do
    expect 2 "--memory-limit $v refused" "$MDPM" compile "$T/mem.mdp" -o "$T/mem_bad.mdpm" --memory-limit "$v"
done

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
