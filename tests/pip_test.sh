#!/bin/sh
# SPDX-License-Identifier: MIT
# pip_test.sh SRCROOT VERSION [--build] -- the Python package installs the way
# Python packages do (pyproject.toml, meson-python): in a venv that sees
# Debian's numpy, `pip install --no-build-isolation --no-index .` from a copy
# of the source tree, offline; then, from another directory, `import mdpm`
# finds the venv's copy, mdpm.__version__ and importlib.metadata.version()
# are VERSION, and a compile and a classification through the installed
# package give what `mdpm compile` and `mdpm classify` ($MDPM) give.  With
# --build also `python3 -m build --no-isolation`: an sdist and a wheel, the
# wheel built from the sdist (so the sdist holds everything it needs),
# holding the package and nothing of C.  Exit 77 (skipped) when python3 lacks
# venv, pip, meson-python or numpy, saying which.  Prints "N passed, M failed".
set -u
src=$1 want=$2
build=${3:-}
PY=${PYTHON:-/usr/bin/python3}
MDPM=${MDPM:?set MDPM to the mdpm binary}
for mod in venv pip mesonpy numpy; do
    if ! "$PY" -c "import $mod" 2>/dev/null; then
        echo "skipped: $PY has no module $mod (scripts/deps.sh test installs python3-venv python3-pip python3-mesonpy python3-numpy)"
        exit 77
    fi
done
if [ -n "$build" ] && ! "$PY" -c "import build" 2>/dev/null; then
    echo "skipped: $PY has no module build (apt-get install python3-build)"
    exit 77
fi
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0
fail=0
ok() { pass=$((pass + 1)); echo "ok   $1"; }
bad() { fail=$((fail + 1)); echo "FAIL $1"; }
t0=$(date +%s)
# the source tree as a user has it: no build directories, no git metadata
# (meson-python writes its native file into the tree it builds)
mkdir "$T/src"
(cd "$src" && tar --exclude='./build*' --exclude=./.git --exclude='./.mesonpy*' --exclude=./dist \
    --exclude=./mdpm-experiments -cf - .) | tar -C "$T/src" -xf -
"$PY" -m venv --system-site-packages "$T/v" >"$T/venv.log" 2>&1 && ok "venv" || { bad "venv"; cat "$T/venv.log"; }
if "$T/v/bin/python" -m pip install --no-build-isolation --no-index --no-deps "$T/src" >"$T/pip.log" 2>&1; then
    ok "pip install --no-build-isolation . ($(($(date +%s) - t0)) s)"
else
    bad "pip install --no-build-isolation ."; tail -30 "$T/pip.log"
fi
mkdir "$T/elsewhere"
cat >"$T/check.py" <<'PYEOF'
import importlib.metadata
import os
import sys

import numpy as np

import mdpm

want, venv, grid, demo, cli_file, cli_actions = sys.argv[1:7]
fails = 0


def check(what, good, detail=""):
    global fails
    print(("ok   " if good else "FAIL ") + what + ("" if good else ": " + detail))
    fails += not good


here = os.path.realpath(mdpm.__file__)
check("mdpm imported from the venv", here.startswith(os.path.realpath(venv) + os.sep), here)
check("mdpm.__version__ == " + want, mdpm.__version__ == want, mdpm.__version__)
typed = [f for f in ("py.typed", "_mdpm.pyi") if not os.path.exists(os.path.join(os.path.dirname(here), f))]
check("py.typed and _mdpm.pyi installed (PEP 561)", not typed, "missing " + " ".join(typed))
v = importlib.metadata.version("mdpm")
check("importlib.metadata.version('mdpm') == " + want, v == want, v)
met = mdpm.compile(mdpm.Model.read(grid), precision="f32")
with open(cli_file, "rb") as f:
    check("compile: the bytes of mdpm compile --precision f32", met.data == f.read())
rows = []
with open(demo) as f:
    for line in f:
        line = line.split("#")[0].split()
        if line:
            rows.append((line[0], line[1]))
pol = met.policy(rows)
with open(cli_actions) as f:
    want_pol = [int(x) if x != "?" else -1 for x in f.read().split()]
check("policy: mdpm classify's action column", list(pol) == want_pol, "%s vs %s" % (list(pol), want_pol))
sys.exit(1 if fails else 0)
PYEOF
"$MDPM" compile "$src/examples/grid.mdp" -o "$T/grid.mdpm" --precision f32 --quiet
"$MDPM" classify "$T/grid.mdpm" "$src/examples/grid.demo" 2>/dev/null | awk 'NR > 1 { print $2 }' >"$T/actions"
# from a directory without the sources: the installed package, not the tree
if (cd "$T/elsewhere" && "$T/v/bin/python" "$T/check.py" "$want" "$T/v" "$src/examples/grid.mdp" \
        "$src/examples/grid.demo" "$T/grid.mdpm" "$T/actions") >"$T/check.log" 2>&1; then
    ok "the installed package: $(grep -c '^ok' "$T/check.log") checks"
else
    bad "the installed package"; cat "$T/check.log"
fi
sed 's/^/     | /' "$T/check.log"
# meson install with the default prefix: the package goes where this python3
# searches (configure only; docs/python.md)
if meson setup "$T/mi" "$T/src" -Dtests=disabled -Dtools=false -Dpython=enabled -Dmpi=disabled \
        -Dcross_tests=disabled >"$T/mi.log" 2>&1 &&
    meson introspect "$T/mi" --installed >"$T/mi.json" 2>>"$T/mi.log"; then
    dir=$("$PY" -c 'import json, os, sys
d = json.load(open(sys.argv[1]))
print(next(os.path.dirname(os.path.dirname(v)) for k, v in d.items() if k.endswith("mdpm/__init__.py")))' "$T/mi.json")
    "$PY" -c 'import os, sys; sys.exit(os.path.realpath(sys.argv[1]) not in map(os.path.realpath, sys.path))' "$dir" &&
        ok "meson install (default prefix) puts the package on $PY's sys.path: $dir" ||
        bad "meson install (default prefix) puts the package in $dir, not on $PY's sys.path"
else
    bad "meson setup with the default prefix"; tail -20 "$T/mi.log"
fi
if [ -n "$build" ]; then
    t1=$(date +%s)
    # an sdist is `meson dist`, which packs a git checkout's committed files
    if git -C "$src" rev-parse --git-dir >/dev/null 2>&1 &&
        git clone --quiet --no-hardlinks "$src" "$T/git" 2>"$T/clone.log" &&
        git -C "$T/git" checkout --quiet "$(git -C "$src" rev-parse HEAD)"; then
        bsrc=$T/git
        dirty=$(git -C "$src" status --porcelain --untracked-files=no | head -n 3 | tr '\n' ' ')
        [ -n "$dirty" ] && echo "note: the sdist is of HEAD ($(git -C "$src" rev-parse --short HEAD)), not of uncommitted changes: $dirty"
    else
        echo "skip sdist: $src is not a git checkout (meson dist packs one); the wheel only"
        bsrc=$T/src
        build="--wheel"
    fi
    if (cd "$bsrc" && "$PY" -m build --no-isolation $([ "$build" = --wheel ] && echo --wheel) --outdir "$T/dist" .) \
        >"$T/build.log" 2>&1; then
        ok "python3 -m build --no-isolation ($(($(date +%s) - t1)) s)"
    else
        bad "python3 -m build --no-isolation"; tail -30 "$T/build.log"
    fi
    sdist=$(ls "$T/dist"/mdpm-"$want".tar.gz 2>/dev/null)
    wheel=$(ls "$T/dist"/mdpm-"$want"-*.whl 2>/dev/null)
    if [ "$build" != --wheel ]; then
        [ -n "$sdist" ] && ok "sdist $(basename "$sdist")" || bad "no sdist mdpm-$want.tar.gz in: $(ls "$T/dist" 2>/dev/null)"
    fi
    [ -n "$wheel" ] && ok "wheel $(basename "$wheel")" || bad "no wheel mdpm-$want-*.whl in: $(ls "$T/dist" 2>/dev/null)"
    if [ -n "$wheel" ]; then
        "$PY" -c 'import sys, zipfile; print("\n".join(zipfile.ZipFile(sys.argv[1]).namelist()))' "$wheel" >"$T/wheel.list"
        grep -q '^mdpm/__init__.py$' "$T/wheel.list" && grep -q '^mdpm/_mdpm\..*\.so$' "$T/wheel.list" &&
            ok "the wheel holds mdpm/__init__.py and the extension" || bad "the wheel lacks the package: $(cat "$T/wheel.list")"
        extra=$(grep -v -e '^mdpm/' -e '^mdpm-[^/]*\.dist-info/' "$T/wheel.list" | tr '\n' ' ')
        [ -z "$extra" ] && ok "the wheel holds nothing else (no tools, headers, C libraries)" ||
            bad "the wheel also holds: $extra"
    fi
    if [ -n "$sdist" ]; then
        tar -tzf "$sdist" >"$T/sdist.list"
        for f in pyproject.toml meson.build LICENSE lib/rt/metric.c python/mdpm/__init__.py; do
            grep -q "^mdpm-$want/$f$" "$T/sdist.list" || bad "the sdist lacks $f"
        done
        ok "the sdist holds the sources"
    fi
fi
echo "$pass passed, $fail failed ($(($(date +%s) - t0)) s)"
[ "$fail" -eq 0 ]
