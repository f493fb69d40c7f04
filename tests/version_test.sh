#!/bin/sh
# SPDX-License-Identifier: MIT
# version_test.sh VERSION MDPM VERSION_PRINT BUILDROOT SRCROOT [PYTHON]
# -- every place that reports the library's version reports VERSION, the
# project() version Meson passes in: the header macros, `mdpm --version`,
# the generated pkg-config files, the Python package (when PYTHON is given)
# and the newest entry of NEWS.md.  Prints "N passed, M failed".
set -u
want=$1 mdpm=$2 vprint=$3 build=$4 src=$5 py=${6:-}
pass=0
fail=0
ok() { pass=$((pass + 1)); echo "ok   $1"; }
bad() { fail=$((fail + 1)); echo "FAIL $1"; }
check() { # what got
    if [ "$2" = "$want" ]; then ok "$1: $2"; else bad "$1: '$2', project() says '$want'"; fi
}
case $want in
    [0-9]*.[0-9]*.[0-9]*) ok "project version $want is MAJOR.MINOR.PATCH" ;;
    *) bad "project version '$want' is not MAJOR.MINOR.PATCH" ;;
esac
out=$("$vprint")
check "MDPM_VERSION_MAJOR.MINOR.PATCH" "${out%% *}"
check "MDPM_VERSION_STRING" "${out#* }"
line=$("$mdpm" --version)
check "mdpm --version" "$(echo "$line" | sed -n 's/^mdpm \([^ ]*\) (reads metric file formats .*)$/\1/p')"
for pc in mdpm mdpm_rt; do
    f=$build/meson-private/$pc.pc
    if [ -f "$f" ]; then
        check "$pc.pc Version" "$(sed -n 's/^Version: //p' "$f")"
    else
        bad "$pc.pc not generated ($f)"
    fi
done
check "NEWS.md's newest entry" "$(sed -n 's/^## \([0-9][^ ]*\).*/\1/p' "$src/NEWS.md" | head -n 1)"
if [ -n "$py" ]; then
    check "mdpm.__version__" "$(PYTHONPATH="$build/python" "$py" -c 'import mdpm; print(mdpm.__version__)')"
else
    echo "skip mdpm.__version__ (the Python package is not built, or the build is sanitized)"
fi
# The number is written once: no source file but meson.build carries it.
copies=$(cd "$src" && git grep -l -F "\"$want\"" -- '*.c' '*.h' '*.py' '*.in' 2>/dev/null)
[ -z "$copies" ] && ok "no source file spells \"$want\"" || bad "the version is also written in: $copies"
# Every source, header, build file and script says its licence in its first
# two lines (after a shebang).  Not yet: the files other work owned while the
# identifiers were added (NEWS.md, 0.1.0); remove them here once they have it.
if git -C "$src" rev-parse --git-dir >/dev/null 2>&1; then
    missing=""
    for f in $(cd "$src" && git ls-files -- '*.c' '*.h' '*.in' '*.S' '*.ld' '*.sh' '*.py' '*.ini' '*.awk' \
            'meson.build' '*/meson.build' meson_options.txt pyproject.toml scripts/test scripts/demo .ci/run); do
        case $f in formats/* | docs/*) continue ;; esac
        head -n 2 "$src/$f" | grep -q 'SPDX-License-Identifier: MIT' || missing="$missing $f"
    done
    [ -z "$missing" ] && ok "every source file carries SPDX-License-Identifier: MIT" ||
        bad "no SPDX-License-Identifier in:$missing"
    [ -f "$src/LICENSE" ] && grep -q '^Copyright (c) 2026 The mdpm authors$' "$src/LICENSE" &&
        ok "LICENSE" || bad "LICENSE missing or without its copyright line"
else
    echo "skip the SPDX check (not a git checkout)"
fi
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
