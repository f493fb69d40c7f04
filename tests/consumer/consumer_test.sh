#!/bin/sh
# SPDX-License-Identifier: MIT
# consumer_test.sh SRCROOT -- mdpm as a Meson subproject, and installed with
# pkg-config.  Prints "N passed, M failed".
set -u
src=$1
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0
fail=0
ok() { pass=$((pass + 1)); echo "ok   $1"; }
bad() { fail=$((fail + 1)); echo "FAIL $1"; }

# 1. subproject: runtime only, float, like a firmware build
mkdir -p "$T/sub/subprojects"
cp "$src/tests/consumer/meson.build" "$src/tests/consumer/consumer.c" "$T/sub/"
ln -s "$src" "$T/sub/subprojects/mdpm"
if meson setup "$T/sub/b" "$T/sub" -Dmdpm:runtime_only=true -Dmdpm:rt_real=float -Dmdpm:tests=disabled \
        >"$T/sub.log" 2>&1 && meson compile -C "$T/sub/b" >>"$T/sub.log" 2>&1 &&
    "$T/sub/b/consumer" >"$T/out" 2>&1 && grep -q "sizeof(mdpm_real) = 4" "$T/out"; then
    ok "subproject build (runtime only, float) links and runs"
else
    bad "subproject build"; tail -20 "$T/sub.log"; cat "$T/out" 2>/dev/null
fi
grep -q "glpk" "$T/sub/b/build.ninja" && bad "runtime-only subproject pulls in GLPK" || ok "runtime-only subproject needs no GLPK"

# 2. installed: headers, libraries, tool and pkg-config files
# default_library=both: the static and the shared libraries, as a distribution builds them
if meson setup "$T/inst-b" "$src" -Dtests=disabled -Ddefault_library=both --prefix=/usr >"$T/inst.log" 2>&1 &&
    meson compile -C "$T/inst-b" >>"$T/inst.log" 2>&1 &&
    DESTDIR="$T/root" meson install -C "$T/inst-b" >>"$T/inst.log" 2>&1; then
    ok "meson install"
else
    bad "meson install"; tail -20 "$T/inst.log"
fi
pc=$(find "$T/root" -name mdpm_rt.pc | head -n 1)
[ -n "$pc" ] && [ -n "$(find "$T/root" -name mdpm.pc)" ] && ok "pkg-config files installed" || bad "pkg-config files installed"
[ -x "$T/root/usr/bin/mdpm" ] && ok "tool installed" || bad "tool installed"
pcdir=$(dirname "$pc")
for lib in mdpm_rt mdpm; do
    cflags=$(PKG_CONFIG_SYSROOT_DIR="$T/root" PKG_CONFIG_LIBDIR="$pcdir" pkg-config --cflags $lib)
    # the static archives, where the shared libraries are installed beside them
    libs=$(PKG_CONFIG_SYSROOT_DIR="$T/root" PKG_CONFIG_LIBDIR="$pcdir" pkg-config --libs --static $lib |
        sed 's/-lmdpm_rt\b/-l:libmdpm_rt.a/; s/-lmdpm\b/-l:libmdpm.a/')
    # shellcheck disable=SC2086
    if cc -std=c99 $cflags "$src/tests/consumer/consumer.c" -o "$T/c_$lib" $libs && "$T/c_$lib" >/dev/null &&
        ! readelf -d "$T/c_$lib" | grep -q "NEEDED.*libmdpm"; then
        ok "pkg-config $lib, static: compiles, links, runs"
    else
        bad "pkg-config $lib, static"
    fi
done
# ... and against the shared libraries (pkg-config without --static)
libdir=$(dirname "$pcdir")
for lib in mdpm_rt mdpm; do
    cflags=$(PKG_CONFIG_SYSROOT_DIR="$T/root" PKG_CONFIG_LIBDIR="$pcdir" pkg-config --cflags $lib)
    libs=$(PKG_CONFIG_SYSROOT_DIR="$T/root" PKG_CONFIG_LIBDIR="$pcdir" pkg-config --libs $lib)
    # shellcheck disable=SC2086
    if cc -std=c99 $cflags "$src/tests/consumer/consumer.c" -o "$T/s_$lib" $libs &&
        readelf -d "$T/s_$lib" | grep -q "NEEDED.*\[libmdpm_rt\.so\.[0-9]" &&
        LD_LIBRARY_PATH="$libdir" "$T/s_$lib" >/dev/null; then
        ok "pkg-config $lib, shared: compiles, links libmdpm_rt.so, runs"
    else
        bad "pkg-config $lib, shared"
    fi
done
# the host API's header (with the generated mdpm_version.h) from the installed tree
cflags=$(PKG_CONFIG_SYSROOT_DIR="$T/root" PKG_CONFIG_LIBDIR="$pcdir" pkg-config --cflags mdpm)
# shellcheck disable=SC2086
if cc -std=c99 $cflags "$src/tests/version_print.c" -o "$T/version" && [ -n "$("$T/version")" ]; then
    ok "installed mdpm/mdpm.h and mdpm/mdpm_version.h compile: $("$T/version")"
else
    bad "installed mdpm/mdpm.h and mdpm/mdpm_version.h"
fi
# the installed shared libraries export the API and nothing else
if sh "$src/tests/symbols_test.sh" "$T/root/usr/include" "$libdir"/libmdpm_rt.so.*.*.* "$libdir"/libmdpm.so.*.*.* \
        >"$T/symbols.log" 2>&1; then
    ok "installed shared libraries export the API only"
else
    bad "installed shared libraries' symbols"; grep FAIL "$T/symbols.log"
fi
# the installed CMake package: find_package(mdpm) from a tiny CMake project,
# the shared libraries (the default of a both install) and the static ones
if command -v cmake >/dev/null; then
    cfg=$(find "$T/root" -name mdpmConfig.cmake | head -n 1)
    [ -n "$cfg" ] && [ -f "$(dirname "$cfg")/mdpmConfigVersion.cmake" ] && ok "CMake package installed" ||
        bad "CMake package installed"
    mkdir -p "$T/capp"
    cp "$src/tests/consumer/firmware/app.c" "$src/tests/consumer/firmware/board_host.c" \
        "$src/examples/firmware/board.h" "$T/capp/"
    "$T/root/usr/bin/mdpm" compile "$src/examples/fig1.mdp" -o "$T/fig1.mdpm" -q 2>/dev/null &&
        "$T/root/usr/bin/mdpm" export-c "$T/fig1.mdpm" --name fig1_metric -o "$T/capp/fig1_metric.h" 2>/dev/null ||
        bad "the installed tool compiles and exports examples/fig1.mdp"
    for how in shared static; do
        st=OFF
        [ $how = static ] && st=ON
        d=$T/cmake-$how
        if cmake -S "$src/tests/cmake" -B "$d" -DMDPM_FIND=ON -DMDPM_WANT_HOST=ON -DAPP_DIR="$T/capp" \
                -DMDPM_USE_STATIC_LIBS=$st -DCMAKE_PREFIX_PATH="$T/root/usr" >"$d.log" 2>&1 &&
            cmake --build "$d" -j 2 >>"$d.log" 2>&1 &&
            LD_LIBRARY_PATH="$libdir" "$d/host_app" "$src/examples/fig1.mdp" "$T/fig1.mdpm" >"$d.out" 2>&1 &&
            LD_LIBRARY_PATH="$libdir" "$d/app" >>"$d.out" 2>&1 &&
            grep -q "^host: .*: ok$" "$d.out" && grep -q "^fig1: d12 0.050 d13 1.000 double ok$" "$d.out"; then
            ok "find_package(mdpm), $how: mdpm::mdpm and mdpm::mdpm_rt build, run and give fig1's d*"
            # the kind asked for is the kind linked
            if [ $how = shared ]; then
                readelf -d "$d/host_app" | grep -q "NEEDED.*\[libmdpm\.so\.0\]" &&
                    ok "find_package(mdpm), shared: host_app needs libmdpm.so.0" ||
                    bad "find_package(mdpm), shared: host_app does not need libmdpm.so.0"
            else
                readelf -d "$d/host_app" | grep -q "NEEDED.*libmdpm" &&
                    bad "find_package(mdpm), MDPM_USE_STATIC_LIBS: host_app needs a libmdpm .so" ||
                    ok "find_package(mdpm), MDPM_USE_STATIC_LIBS: host_app links the archives"
            fi
        else
            bad "find_package(mdpm), $how"; tail -20 "$d.log"; cat "$d.out" 2>/dev/null
        fi
    done
else
    echo "(cmake not installed: the CMake package is not tested)"
fi
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
