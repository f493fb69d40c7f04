#!/bin/sh
# SPDX-License-Identifier: MIT
# check_table1.sh MDPM -- the quick Table 1 reproduction (8 random MDPs of
# 20-30 states, 4-6 actions, half the states demonstrated, seed 1) must show
# the paper's qualitative claim: the MDP metric beats the transition distance
# and the zero-one distance by clear margins, over all states and over the
# undemonstrated states; and the run must be reproducible bit for bit,
# whatever the number of parallel jobs.  Prints "N passed, M failed".
set -u
EXP=${1:?usage: check_table1.sh MDPM}
T=$(mktemp -d "${TMPDIR:-/tmp}/mdpm-xp.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT INT TERM
mkdir "$T/a" "$T/b"
pass=0 fail=0
ok() { pass=$((pass + 1)); }
bad() { fail=$((fail + 1)); echo "FAIL: $*" >&2; }

"$EXP" experiment table1 --quick --seed 1 --jobs 2 --no-plot --quiet --out "$T/a" > "$T/a/tsv" \
  && ok || bad "table1 --quick (jobs 2) failed"
"$EXP" experiment table1 --quick --seed 1 --jobs 1 --no-plot --quiet --out "$T/b" > "$T/b/tsv" \
  && ok || bad "table1 --quick (jobs 1) failed"
cat "$T/a/tsv"
head -1 "$T/a/tsv" | grep -q "^method	all_mean	all_std	unseen_mean	unseen_std	trials$" \
  && ok || bad "TSV header"
for f in tsv table1.csv table1_trials.csv; do
  cmp -s "$T/a/$f" "$T/b/$f" && ok || bad "$f differs between --jobs 2 and --jobs 1"
done

# col: 2 = all states, 4 = undemonstrated states
get() { awk -F'\t' -v m="$1" -v c="$2" '$1 == m { print $c }' "$T/a/tsv"; }
margin() { # name a b col min: a - b >= min
  if awk -v a="$(get "$2" "$4")" -v b="$(get "$3" "$4")" -v k="$5" \
       'BEGIN { exit !(a != "" && b != "" && a - b >= k) }'; then ok
  else bad "$1: $2 ($(get "$2" "$4")) - $3 ($(get "$3" "$4")) < $5"; fi
}
margin "all states" mdp transition 2 5
margin "all states" mdp zero-one 2 10
margin "undemonstrated" mdp transition 4 10
margin "undemonstrated" mdp zero-one 4 20
margin "all states, LOO sigma" mdp-loo transition-loo 2 5
margin "all states, LOO sigma" mdp-loo zero-one-loo 2 10
margin "undemonstrated, LOO sigma" mdp-loo transition-loo 4 10
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
