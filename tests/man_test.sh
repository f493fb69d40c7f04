#!/bin/sh
# SPDX-License-Identifier: MIT
# man_test.sh MDPM MANDIR -- the manual pages and the bash completion that
# tools/man/genman.sh generated: a page for every command `mdpm --help`
# lists and no other, each rendering without groff warnings, each naming
# every long option of its command's --help, and a completion that offers
# the commands and their options.
set -u
mdpm=${1:?usage: man_test.sh MDPM MANDIR}
dir=${2:?usage: man_test.sh MDPM MANDIR}
pass=0 fail=0
ok() { pass=$((pass + 1)); echo "ok   $*"; }
bad() { fail=$((fail + 1)); echo "FAIL $*"; }
T=$(mktemp -d) || exit 1
trap 'rm -rf "$T"' EXIT

cmds=$("$mdpm" --help | awk '/^Commands:/ { on = 1; next } on && /^  [a-z]/ { print $1 } on && /^$/ { exit }')
[ -n "$cmds" ] && ok "mdpm --help lists commands" || bad "mdpm --help lists no commands"
want=$( (echo mdpm.1; for c in $cmds; do echo "mdpm-$c.1"; done) | sort)
have=$(cd "$dir" && ls -- *.1 | sort)
[ "$want" = "$have" ] && ok "one page per command, no other" || bad "pages: want $(echo $want), have $(echo $have)"

render() { groff -man -Tutf8 -ww "$1" 2>"$T/warn" | col -b 2>/dev/null || groff -man -Tascii "$1" | sed 's/.\x08//g'; }
for p in $have; do
    render "$dir/$p" >"$T/page"
    [ ! -s "$T/warn" ] && ok "$p renders without warnings" || bad "$p: groff says $(head -n 3 "$T/warn")"
    for s in NAME SYNOPSIS DESCRIPTION "EXIT STATUS" "SEE ALSO"; do
        grep -q "^$s" "$T/page" || bad "$p: no $s section"
    done
    if [ "$p" = mdpm.1 ]; then
        miss=""
        for c in $cmds; do grep -q "$c" "$T/page" || miss="$miss $c"; done
        [ -z "$miss" ] && ok "mdpm.1 names every command" || bad "mdpm.1 lacks:$miss"
        continue
    fi
    c=${p#mdpm-}
    c=${c%.1}
    miss=""
    # hyphens may be rendered as U+2010 and lines hyphenated: compare on a
    # copy with ASCII hyphens and no line breaks inside words
    tr -d '\n' <"$T/page" | sed 's/\xe2\x80\x90/-/g; s/\xe2\x88\x92/-/g' >"$T/flat"
    for o in $("$mdpm" "$c" --help | grep -o -- '--[a-z][a-z0-9-]*' | sort -u); do
        grep -q -- "$o" "$T/flat" || miss="$miss $o"
    done
    [ -z "$miss" ] && ok "$p names every option of 'mdpm $c --help'" || bad "$p lacks:$miss"
done

# the completion: commands at word 1, a command's options after a dash
if [ -f "$dir/mdpm" ] && command -v bash >/dev/null 2>&1; then
    bash -n "$dir/mdpm" && ok "completion: bash syntax" || bad "completion: bash syntax"
    got=$(bash -c '. "$1"; COMP_WORDS=(mdpm cla); COMP_CWORD=1; _mdpm; echo "${COMPREPLY[*]}"' sh "$dir/mdpm")
    [ "$got" = classify ] && ok "completion: 'mdpm cla' -> classify" || bad "completion: 'mdpm cla' -> '$got'"
    got=$(bash -c '. "$1"; COMP_WORDS=(mdpm classify x.mdpm --si); COMP_CWORD=3; _mdpm; echo "${COMPREPLY[*]}"' sh "$dir/mdpm")
    [ "$got" = --sigma ] && ok "completion: 'mdpm classify --si' -> --sigma" || bad "completion: 'mdpm classify --si' -> '$got'"
    got=$(bash -c '. "$1"; COMP_WORDS=(mdpm compile --le); COMP_CWORD=2; _mdpm; echo "${COMPREPLY[*]}"' sh "$dir/mdpm")
    [ "$got" = --learner ] && ok "completion: 'mdpm compile --le' -> --learner" || bad "completion: 'mdpm compile --le' -> '$got'"
else
    bad "no completion file (or no bash)"
fi
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
