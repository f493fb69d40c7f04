#!/bin/sh
# SPDX-License-Identifier: MIT
# score_test.sh -- `mdpm score` on a hand-worked model: the rates all,
# undemonstrated, best-constant and uniform-random, and the rule that every
# answer ('?' included) is correct where every action is optimal.
# Needs MDPM (the binary); MDPM_EXAMPLES is not used.
set -u
MDPM=${MDPM:?set MDPM to the mdpm binary}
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
# same NAME WANT: stdout of the last expect is exactly WANT (printf-style \t, \n)
same() {
    printf "$2" >"$T/want"
    if cmp -s "$T/out" "$T/want"; then ok "$1"; else
        bad "$1"
        echo "     got:"; sed 's/^/     | /' "$T/out"
        echo "     want:"; sed 's/^/     | /' "$T/want"
    fi
}

# The model, by hand (gamma 0.5; every reward 0 but stay at c):
#   c: stay earns 1 forever, V(c) = 1 / (1 - 0.5) = 2; go and jump lead to
#      g, worth 0.                        Q(c) = (2, 0, 0)      optimal {stay}
#   b: go and jump both reach c, 0.5 * 2 = 1; stay 0.5 * V(b).
#                                         Q(b) = (0.5, 1, 1)    optimal {go, jump}
#   a: go reaches b, 0.5 * 1; stay 0.5 * V(a); jump reaches g.
#                                         Q(a) = (0.25, 0.5, 0) optimal {go}
#   g: absorbing, every action 0.         Q(g) = (0, 0, 0)      optimal: all three
cat >"$T/h.mdp" <<'EOF'
discount: 0.5
values: reward
states: a b c g
actions: stay go jump
T: stay identity
T: go : a : b 1.0
T: go : b : c 1.0
T: go : c : g 1.0
T: go : g : g 1.0
T: jump : a : g 1.0
T: jump : b : c 1.0
T: jump : c : g 1.0
T: jump : g : g 1.0
R: stay : c : c 1.0
EOF
expect 0 "solve the hand-worked model" "$MDPM" solve "$T/h.mdp"
[ "$(cut -f1,6 "$T/out" | tr '\t\n' ': ')" = "state:optimal a:go b:go,jump c:stay g:stay,go,jump " ] &&
    ok "optimal sets as worked by hand" || bad "optimal sets as worked by hand ($(cut -f6 "$T/out" | tr '\n' ' '))"

# A policy as classify prints it: a right; b '?' (a tie where two of three
# actions are optimal: wrong); c wrong; g '?' (every action optimal: right).
printf 'state\taction\tp_stay\tp_go\tp_jump\n' >"$T/p1"
printf 'a\tgo\t0.2\t0.6\t0.2\nb\t?\t0.1\t0.45\t0.45\nc\tgo\t0.3\t0.4\t0.3\ng\t?\t0.4\t0.2\t0.4\n' >>"$T/p1"

# Every state: all = 2/4.  Per action, the states where it is optimal:
# stay {c,g} 2, go {a,b,g} 3, jump {b,g} 2: best-constant go 3/4.
# uniform-random = (1/3 + 2/3 + 1/3 + 3/3) / 4 = 7/12.
expect 0 "score, every state" "$MDPM" score "$T/h.mdp" "$T/p1"
same "score: all 1/2, best-constant go 3/4, uniform-random 7/12" \
    'all\t0.5\nbest-constant\t0.75\tgo\nuniform-random\t0.583333333\n'

# a and b demonstrated: the context rates are over {c, g}.  undemonstrated
# = 1/2 (c wrong, g right); stay {c,g} 2/2, go {g} 1/2, jump {g} 1/2:
# best-constant stay 1 (go over every state); uniform (1/3 + 1) / 2 = 2/3.
printf 'a stay\nb go\n' >"$T/d_ab"
expect 0 "score --demo a,b" "$MDPM" score "$T/h.mdp" "$T/p1" --demo "$T/d_ab"
same "score --demo a,b: undemonstrated 1/2, best-constant stay 1, uniform-random 2/3" \
    'all\t0.5\nundemonstrated\t0.5\nbest-constant\t1\tstay\nuniform-random\t0.666666667\n'

# a demonstrated: over {b, c, g}.  undemonstrated 1/3 (only g); stay {c,g},
# go {b,g}, jump {b,g}: a three-way tie at 2/3, the lowest index (stay)
# printed; uniform (2/3 + 1/3 + 1) / 3 = 2/3.
printf 'a go\n' >"$T/d_a"
expect 0 "score --demo a" "$MDPM" score "$T/h.mdp" "$T/p1" --demo "$T/d_a"
same "score --demo a: a tie of all three actions prints the lowest (stay)" \
    'all\t0.5\nundemonstrated\t0.333333333\nbest-constant\t0.666666667\tstay\nuniform-random\t0.666666667\n'

# every state demonstrated: no state left, nan and no action
printf 'a go\nb go\nc stay\ng go\n' >"$T/d_all"
expect 0 "score --demo of every state" "$MDPM" score "$T/h.mdp" "$T/p1" --demo "$T/d_all"
same "score --demo of every state: nan, ACTION -" \
    'all\t0.5\nundemonstrated\tnan\nbest-constant\tnan\t-\nuniform-random\tnan\n'

# '?' everywhere: right only at g, where every action is optimal
printf 'state\taction\na\t?\nb\t?\nc\t?\ng\t?\n' >"$T/p_tie"
expect 0 "score, '?' everywhere" "$MDPM" score "$T/h.mdp" "$T/p_tie"
same "'?' counts at g alone (1/4)" 'all\t0.25\nbest-constant\t0.75\tgo\nuniform-random\t0.583333333\n'
expect 0 "score --demo a,b, '?' everywhere" "$MDPM" score "$T/h.mdp" "$T/p_tie" --demo "$T/d_ab"
[ "$(sed -n 2p "$T/out")" = "$(printf 'undemonstrated\t0.5')" ] && ok "'?' at g counts among the undemonstrated (1/2)" ||
    bad "'?' at g counts among the undemonstrated ($(sed -n 2p "$T/out"))"

# every answer at g is right, printed or not; an optimal policy scores 1
for ga in stay go jump '?'; do
    printf 'state\taction\na\tgo\nb\tjump\nc\tstay\ng\t%s\n' "$ga" >"$T/p_g"
    expect 0 "score, g answered $ga" "$MDPM" score "$T/h.mdp" "$T/p_g"
    [ "$(head -n 1 "$T/out")" = "$(printf 'all\t1')" ] && ok "g answered $ga: all 1" || bad "g answered $ga: $(head -n 1 "$T/out")"
done

# indices for names: the same rates
printf 'state\taction\n0\t1\n1\t?\n2\t1\n3\t?\n' >"$T/p_idx"
expect 0 "score, a policy with indices" "$MDPM" score "$T/h.mdp" "$T/p_idx"
same "indices give the same rates" 'all\t0.5\nbest-constant\t0.75\tgo\nuniform-random\t0.583333333\n'

# a model without names: ACTION is an index
sed -e 's/^states: .*/states: 4/' -e 's/^actions: .*/actions: 3/' \
    -e 's/\bstay\b/0/g' -e 's/\bgo\b/1/g' -e 's/\bjump\b/2/g' \
    -e 's/\ba\b/0/g' -e 's/\bb\b/1/g' -e 's/\bc\b/2/g' -e 's/\bg\b/3/g' "$T/h.mdp" >"$T/h4.mdp"
expect 0 "score, a model without names" "$MDPM" score "$T/h4.mdp" "$T/p_idx"
same "without names, best-constant prints the index (1)" 'all\t0.5\nbest-constant\t0.75\t1\nuniform-random\t0.583333333\n'

# --layout counts the same states
expect 0 "score --layout 2x2" "$MDPM" score "$T/h.mdp" "$T/p1" --layout 2x2
grep -q '^policy (2 of 4 states optimal)$' "$T/out" && ok "layout: 2 of 4 optimal" || bad "layout: 2 of 4 optimal"
head -n 3 "$T/out" >"$T/head" && mv "$T/head" "$T/out"
same "--layout: the rates first" 'all\t0.5\nbest-constant\t0.75\tgo\nuniform-random\t0.583333333\n'

# --help states the lines and the rule
expect 0 "score --help" "$MDPM" score --help
for w in 'best-constant   RATE  ACTION' 'uniform-random  RATE' 'every action is optimal' 'lowest index'; do
    grep -q "$w" "$T/out" && ok "help: $w" || bad "help: $w"
done

# errors and exit codes as before
printf 'state\taction\na\tgo\nb\tgo\nc\tgo\n' >"$T/p_short"
expect 2 "a policy without a state" "$MDPM" score "$T/h.mdp" "$T/p_short"
grep -q "no line for state 3" "$T/err" && ok "missing state named" || bad "missing state named"
printf 'state\taction\na\tfly\n' >"$T/p_bad"
expect 2 "an unknown action" "$MDPM" score "$T/h.mdp" "$T/p_bad"
grep -q "p_bad:2:3: unknown action 'fly'" "$T/err" && ok "unknown action at file:line:col" || bad "unknown action at file:line:col"
expect 2 "no POLICY" "$MDPM" score "$T/h.mdp"
expect 1 "a missing policy file" "$MDPM" score "$T/h.mdp" "$T/nonesuch"
[ ! -s "$T/out" ] && ok "no rates on an error" || bad "no rates on an error"

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
