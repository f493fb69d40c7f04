#!/bin/sh
# SPDX-License-Identifier: MIT
# symbols_test.sh INCLUDEDIR LIBMDPM_RT.so [LIBMDPM.so] -- the shared
# libraries export the public API and nothing else: every defined dynamic
# symbol is named mdpm_ + a letter (never an mdpm__ internal) and is declared
# in a header of INCLUDEDIR/mdpm; each library has a soname and exports
# something; libmdpm.so does not re-export the runtime but needs
# libmdpm_rt.so.  Run by meson test (a shared or both build) and by
# tests/consumer/consumer_test.sh on the installed libraries.
# Prints "N passed, M failed".
set -u
inc=$1
shift
pass=0
fail=0
ok() { pass=$((pass + 1)); echo "ok   $1"; }
bad() { fail=$((fail + 1)); echo "FAIL $1"; }
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
cat "$inc"/mdpm/*.h >"$T/headers"
for lib in "$@"; do
    name=$(basename "$lib")
    # defined dynamic symbols, without the version node (an absolute symbol)
    if ! nm -D --defined-only "$lib" >"$T/nm" 2>"$T/nm.err"; then
        bad "$name: nm -D failed: $(cat "$T/nm.err")"
        continue
    fi
    awk '$2 != "A" { sub(/@.*/, "", $3); print $3 }' "$T/nm" | sort -u >"$T/$name.syms"
    n=$(wc -l <"$T/$name.syms")
    [ "$n" -gt 0 ] && ok "$name exports $n symbols" || bad "$name exports nothing"
    leaked=$(grep -v '^mdpm_[a-z0-9]' "$T/$name.syms" | tr '\n' ' ')
    [ -z "$leaked" ] && ok "$name: every export is mdpm_*, none mdpm__*" || bad "$name exports non-API symbols: $leaked"
    undeclared=""
    for s in $(grep '^mdpm_[a-z0-9]' "$T/$name.syms"); do
        grep -q "\\b$s\\b" "$T/headers" || undeclared="$undeclared $s"
    done
    [ -z "$undeclared" ] && ok "$name: every export is declared in $inc/mdpm" ||
        bad "$name exports symbols no public header declares:$undeclared"
    soname=$(readelf -d "$lib" | sed -n 's/.*(SONAME).*\[\(.*\)\].*/\1/p')
    case $soname in
        lib*.so.[0-9]*) ok "$name: soname $soname" ;;
        *) bad "$name: soname '$soname'" ;;
    esac
done
if [ $# -ge 2 ]; then
    rt=$(basename "$1") host=$(basename "$2")
    grep -q '^mdpm_rt_open_f' "$T/$rt.syms" && ok "$rt exports mdpm_rt_open_f*" || bad "$rt lacks mdpm_rt_open_f*"
    grep -q '^mdpm_compile$' "$T/$host.syms" && ok "$host exports mdpm_compile" || bad "$host lacks mdpm_compile"
    both=$(comm -12 "$T/$rt.syms" "$T/$host.syms" | tr '\n' ' ')
    [ -z "$both" ] && ok "$host does not re-export the runtime" || bad "$host re-exports: $both"
    readelf -d "$2" | grep -q 'NEEDED.*\[libmdpm_rt\.so' && ok "$host needs libmdpm_rt.so" ||
        bad "$host does not record libmdpm_rt.so as NEEDED"
fi
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
