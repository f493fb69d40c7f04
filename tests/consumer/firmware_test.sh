#!/bin/sh
# SPDX-License-Identifier: MIT
# firmware_test.sh SRCROOT MDPM -- the runtime in a consumer's firmware build,
# the three ways docs/building.md describes, each natively and for a
# Cortex-M4F (arm-none-eabi-gcc; run under qemu-system-arm when installed):
#   1. a Meson project with subprojects/mdpm.wrap ([provide]), runtime only,
#      configured with our own cross/cortex-m4f.ini (which must not set
#      options the consumer's project lacks);
#   2. a CMake project that add_subdirectory()s lib/rt (MDPM_RT_REAL);
#   3. a CMake project that find_package()s a runtime-only cross install of
#      mdpm (meson install --destdir), the installed CMake package;
# and, configured only, a Meson project that asks for the host library (no
# tools, tests or Python may come with it).  Each build compiles
# tests/consumer/firmware/app.c, which checks the metric of
# examples/fig1.mdp (compiled here by MDPM, the host tool) against the
# paper's hand-worked distances.  Prints "N passed, M failed"; exit 77
# (skipped) only when arm-none-eabi-gcc or cmake are missing.
set -u
src=$1
mdpm=$2
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0
fail=0
ok() { pass=$((pass + 1)); echo "ok   $1"; }
bad() { fail=$((fail + 1)); echo "FAIL $1"; }
for t in arm-none-eabi-gcc cmake; do
    command -v $t >/dev/null || { echo "SKIP: $t not installed"; exit 77; }
done
qemu=no
command -v qemu-system-arm >/dev/null && qemu=yes
fw=$src/tests/consumer/firmware

# The consumer's sources: app.c, the metric as C, the boards.
mkdir -p "$T/app"
cp "$fw/app.c" "$fw/board_host.c" "$fw/meson.build" "$src/examples/firmware/board.c" \
    "$src/examples/firmware/board.h" "$src/examples/firmware/mps2-an386.ld" "$T/app/"
if "$mdpm" compile "$src/examples/fig1.mdp" -o "$T/fig1.mdpm" -q &&
    "$mdpm" export-c "$T/fig1.mdpm" --name fig1_metric -o "$T/app/fig1_metric.h"; then
    ok "fig1 metric exported as C"
else
    bad "fig1 metric exported as C"
fi
mkdir -p "$T/app/subprojects"
cp "$fw/mdpm.wrap" "$T/app/subprojects/"
ln -s "$src" "$T/app/subprojects/mdpm"

# check NAME LOG OUT WANT -- OUT (the app's output) is WANT's line
check() {
    if grep -q "^fig1: d12 0.050 d13 1.000 $3 ok$" "$2"; then
        ok "$1: runs, answers as worked by hand ($3)"
    else
        bad "$1: output"; tail -5 "$2"
    fi
}

# ---- 1. Meson subproject through the wrap's [provide]
if meson setup "$T/m-native" "$T/app" >"$T/m-native.log" 2>&1 &&
    meson compile -C "$T/m-native" >>"$T/m-native.log" 2>&1; then
    ok "meson subproject, native: configures and builds"
    "$T/m-native/app" >"$T/m-native.out" 2>&1
    check "meson subproject, native" "$T/m-native.out" double
else
    bad "meson subproject, native"; tail -20 "$T/m-native.log"
fi
# only the runtime: seven sources, no GLPK, no tool, no tests
if [ -f "$T/m-native/build.ninja" ] && ! grep -q glpk "$T/m-native/build.ninja" &&
    ! grep -q "tools/mdpm\b" "$T/m-native/build.ninja" && ! grep -q "test_runtime" "$T/m-native/build.ninja"; then
    ok "meson subproject builds the runtime only (no GLPK, tools or tests)"
else
    bad "meson subproject builds more than the runtime"
fi
# with the host library (configured only: the parent asks for dependency('mdpm')):
# the library and GLPK, still no tools, tests, Python, MPI or benchmarks
mkdir -p "$T/host/subprojects"
cp "$fw/mdpm.wrap" "$T/host/subprojects/"
ln -s "$src" "$T/host/subprojects/mdpm"
cp "$src/tests/cmake/host.c" "$T/host/"
printf '%s\n' "project('host-consumer', 'c', default_options : ['c_std=c99'])" \
    "executable('host_app', 'host.c', dependencies : [dependency('mdpm'), meson.get_compiler('c').find_library('m')])" \
    >"$T/host/meson.build"
if meson setup "$T/h" "$T/host" >"$T/h.log" 2>&1; then
    if grep -q "^build subprojects/mdpm/lib/host/libmdpm.a:" "$T/h/build.ninja" &&
        ! grep -Eq "^build subprojects/mdpm/(tools|tests|bench|python|experiments)/" "$T/h/build.ninja"; then
        ok "meson subproject with the host library: libmdpm, and no tools, tests, Python or benchmarks"
    else
        bad "meson subproject with the host library builds more than the libraries"
        grep -E "^build subprojects/mdpm/(tools|tests|bench|python|experiments)/" "$T/h/build.ninja" | head -5
    fi
else
    bad "meson subproject with the host library: configure"; tail -20 "$T/h.log"
fi
if meson setup "$T/m-m4f" "$T/app" --cross-file "$src/cross/cortex-m4f.ini" >"$T/m-m4f.log" 2>&1 &&
    meson compile -C "$T/m-m4f" >>"$T/m-m4f.log" 2>&1 && [ -f "$T/m-m4f/app.elf" ]; then
    ok "meson subproject, Cortex-M4F with cross/cortex-m4f.ini: configures, builds, links app.elf"
    if [ $qemu = yes ]; then
        if meson test -C "$T/m-m4f" >>"$T/m-m4f.log" 2>&1; then
            ok "meson test runs app.elf under QEMU (the cross file's exe_wrapper)"
        else
            bad "meson test (QEMU) in the Cortex-M4F build"; tail -20 "$T/m-m4f/meson-logs/testlog.txt"
        fi
        sh "$src/cross/qemu-run.sh" mps2-an386 "$T/m-m4f/app.elf" >"$T/m-m4f.out" 2>&1
        check "meson subproject, Cortex-M4F (QEMU mps2-an386)" "$T/m-m4f.out" float
    fi
else
    bad "meson subproject, Cortex-M4F"; tail -20 "$T/m-m4f.log"
fi

# ---- 2. CMake add_subdirectory(lib/rt)
cm=$src/tests/cmake
mkdir -p "$T/c"
cp "$cm/CMakeLists.txt" "$T/c/"
cmake_build() { # DIR ARGS... -- configure and build $T/c (the project) in DIR
    d=$1
    shift
    cmake -S "$T/c" -B "$d" -DAPP_DIR="$T/app" "$@" >"$d.log" 2>&1 &&
        cmake --build "$d" -j 2 >>"$d.log" 2>&1
}
if cmake_build "$T/c-native" -DMDPM_SRC="$src"; then
    ok "cmake add_subdirectory(lib/rt), native: configures and builds"
    "$T/c-native/app" >"$T/c-native.out" 2>&1
    check "cmake add_subdirectory, native" "$T/c-native.out" double
else
    bad "cmake add_subdirectory, native"; tail -20 "$T/c-native.log"
fi
if cmake_build "$T/c-float" -DMDPM_SRC="$src" -DMDPM_RT_REAL=float; then
    "$T/c-float/app" >"$T/c-float.out" 2>&1
    check "cmake add_subdirectory, native, MDPM_RT_REAL=float" "$T/c-float.out" float
else
    bad "cmake add_subdirectory, MDPM_RT_REAL=float"; tail -20 "$T/c-float.log"
fi
if cmake_build "$T/c-m4f" -DMDPM_SRC="$src" -DCMAKE_TOOLCHAIN_FILE="$cm/cortex-m4f.cmake"; then
    ok "cmake add_subdirectory(lib/rt), Cortex-M4F toolchain file: builds app.elf"
    if [ $qemu = yes ]; then
        sh "$src/cross/qemu-run.sh" mps2-an386 "$T/c-m4f/app.elf" >"$T/c-m4f.out" 2>&1
        check "cmake add_subdirectory, Cortex-M4F (QEMU mps2-an386)" "$T/c-m4f.out" float
    fi
else
    bad "cmake add_subdirectory, Cortex-M4F"; tail -20 "$T/c-m4f.log"
fi
# The two builds list the same runtime sources.
meson_src=$(sed -n "/^mdpm_rt_src = files(/,/)/p" "$src/lib/rt/meson.build" | grep -o "'[a-z_0-9]*\.c'" | tr -d "'" | sort)
cmake_src=$(sed -n "/^add_library(mdpm_rt STATIC/,/)/p" "$src/lib/rt/CMakeLists.txt" | grep -o "[a-z_0-9]*\.c" | sort)
if [ -n "$meson_src" ] && [ "$meson_src" = "$cmake_src" ]; then
    ok "lib/rt/CMakeLists.txt and lib/rt/meson.build list the same sources"
else
    bad "lib/rt sources: meson [$meson_src] cmake [$cmake_src]"
fi

# ---- 3. find_package(mdpm) against a runtime-only cross install
if meson setup "$T/rt-m4f" "$src" --cross-file "$src/cross/cortex-m4f.ini" --prefix=/opt/mdpm-m4f \
        >"$T/rt-m4f.log" 2>&1 && meson compile -C "$T/rt-m4f" >>"$T/rt-m4f.log" 2>&1 &&
    meson install -C "$T/rt-m4f" --destdir "$T/stage" >>"$T/rt-m4f.log" 2>&1; then
    ok "mdpm itself with cross/cortex-m4f.ini: runtime only, installed to a staging tree"
else
    bad "mdpm cross install"; tail -20 "$T/rt-m4f.log"
fi
# The staged tree is moved before use: the package must find itself there.
mv "$T/stage/opt/mdpm-m4f" "$T/moved"
if cmake_build "$T/f-m4f" -DCMAKE_TOOLCHAIN_FILE="$cm/cortex-m4f.cmake" -DMDPM_FIND=ON \
        -DCMAKE_PREFIX_PATH="$T/moved"; then
    ok "find_package(mdpm COMPONENTS mdpm_rt) from the moved install, Cortex-M4F: builds app.elf"
    if [ $qemu = yes ]; then
        sh "$src/cross/qemu-run.sh" mps2-an386 "$T/f-m4f/app.elf" >"$T/f-m4f.out" 2>&1
        check "find_package, Cortex-M4F (QEMU mps2-an386)" "$T/f-m4f.out" float
    fi
else
    bad "find_package, Cortex-M4F"; tail -20 "$T/f-m4f.log"
fi
# ... and refuses it for what it does not hold: a 64-bit host, the host library
if cmake_build "$T/f-host" -DMDPM_FIND=ON -DCMAKE_PREFIX_PATH="$T/moved"; then
    bad "find_package accepted a 32-bit Cortex-M4F install for a 64-bit host build"
elif grep -q "4-byte pointers" "$T/f-host.log"; then
    ok "find_package refuses a Cortex-M4F install for a host build (pointer size)"
else
    bad "find_package on the host: no pointer-size message"; tail -20 "$T/f-host.log"
fi
if cmake_build "$T/f-host2" -DCMAKE_TOOLCHAIN_FILE="$cm/cortex-m4f.cmake" -DMDPM_FIND=ON \
        -DMDPM_WANT_HOST=ON -DCMAKE_PREFIX_PATH="$T/moved"; then
    bad "find_package(mdpm COMPONENTS mdpm) accepted a runtime-only install"
elif grep -q "component mdpm is not in this install" "$T/f-host2.log"; then
    ok "find_package(mdpm COMPONENTS mdpm) refuses a runtime-only install, saying why"
else
    bad "find_package COMPONENTS mdpm: no message"; tail -20 "$T/f-host2.log"
fi
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
