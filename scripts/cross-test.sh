#!/bin/sh
# SPDX-License-Identifier: MIT
# cross-test.sh -- build the runtime for microcontrollers, run it under QEMU and
# compare every answer with the host's.
#
# Usage: scripts/cross-test.sh [--require] [--only TARGET[,TARGET...]]
#
# For each target: `meson setup --cross-file cross/TARGET.ini` builds lib/rt
# (float, runtime only); the test image (cross/test/main.c, cross/board/) is
# linked against that libmdpm_rt.a and run under QEMU with semihosting; its
# output is compared with `build/tools/mdpm classify` and `mdpm query`
# (double arithmetic): the same argmax for every state, the same query state,
# every probability within a relative tolerance of 1e-5 (docs/targets.md
# derives it).  examples/firmware is built and run on Cortex-M4F too.
#
# Targets: host-float (native cc, float runtime: no QEMU needed), cortex-m0
# (QEMU microbit), cortex-m3 (mps2-an385), cortex-m4f (mps2-an386), rv32imac
# (riscv32 virt), and firmware (examples/firmware with make, on mps2-an386).
# A missing cross compiler, QEMU or make skips what needs it with
# "skipped: TOOL not found" (exit 0 if nothing failed); --require makes a
# missing tool a failure.  Prints "N passed, M failed"; exit 1 on any failure.
set -eu
cd "$(dirname "$0")/.."
root=$PWD

require=0
only=""
while [ $# -gt 0 ]; do
    case $1 in
        --require) require=1 ;;
        --only)
            [ $# -ge 2 ] || { echo "cross-test.sh: --only needs a target list" >&2; exit 2; }
            only=$2
            shift
            ;;
        -h | --help)
            sed -n '2,/^set -eu/p' "$0" | sed '$d; s/^# \{0,1\}//'
            exit 0
            ;;
        *)
            echo "cross-test.sh: unknown argument '$1' (try --help)" >&2
            exit 2
            ;;
    esac
    shift
done

TOL=1e-5 # relative, target float vs host double; see docs/targets.md
data=$root/build-cross-data
mdpm=$root/build/tools/mdpm
passed=0
failed=0
skipped=""

result() { # one "PASS ..."/"FAIL ..." line, possibly followed by details
    printf '%s\n' "$1"
    case $1 in
        PASS*) passed=$((passed + 1)) ;;
        FAIL*) failed=$((failed + 1)) ;;
    esac
}

summary() {
    if [ "$require" -eq 0 ]; then
        for s in $skipped; do
            echo "skipped: $s not found"
        done
    fi
    echo "$passed passed, $failed failed"
    [ "$failed" -eq 0 ]
    exit $?
}

have() { command -v "$1" >/dev/null 2>&1; }

# Missing cross tools: skip (or fail with --require), once per tool.
missing() {
    case " $skipped " in *" $1 "*) return ;; esac
    if [ "$require" -eq 1 ]; then
        result "FAIL tools: $1 not found (--require)"
    fi
    skipped="$skipped $1"
}

wanted() { [ -z "$only" ] || case ",$only," in *",$1,"*) return 0 ;; *) return 1 ;; esac; }

# ---------------------------------------------------------------- host side
for t in meson ninja cc awk timeout; do
    if ! have "$t"; then
        result "FAIL tools: $t not found (needed on the host)"
        summary
    fi
done
if [ ! -d build ]; then
    meson setup build -Dtests=disabled >/dev/null
fi
if ! ninja -C build tools/mdpm >/dev/null; then
    result "FAIL host: ninja -C build tools/mdpm"
    summary
fi
# MDPM_CROSS_DATA lets the cross builds (cross/meson.build) reuse these metrics.
export MDPM_CROSS_DATA="$data"
if ! sh cross/test/gen-cases.sh "$mdpm" "$root" "$data"; then
    result "FAIL host: cross/test/gen-cases.sh (mdpm compile / export-c / classify / query)"
    summary
fi

# --------------------------------------------------------------- per target
# cross_value FILE KEY: the list or string KEY = ... of a cross file, as words.
cross_value() {
    sed -n "s/^$2 = //p" "$1" | head -n 1 | tr -d "[],'"
}

# check_image TARGET LOG STATUS: the image's own checks and every case
# (cross/test/check.sh), counted; then the measured stack and a bit-for-bit
# comparison with the host-float run.
check_image() {
    t=$1 log=$2 rc=$3
    MDPM_CROSS_TOL=$TOL sh cross/test/check.sh "$t" "$data" "$log" "$rc" >"$log.check" || true
    pending=""
    while IFS= read -r l; do
        case $l in
            PASS* | FAIL*)
                [ -n "$pending" ] && result "$pending"
                pending=$l
                ;;
            *) pending="$pending
$l" ;;
        esac
    done <"$log.check"
    [ -n "$pending" ] && result "$pending"
    awk -v t="$t" '$1 == "stack" { for (i = 3; i < NF; i += 2) if ($(i + 1) > s[$i]) s[$i] = $(i + 1) }
        END { printf "  %s measured stack (bytes below the caller): open %d, classify %d, query %d\n", t, s["open"], s["classify"], s["query"] }' "$log"
    if [ -f "$hostlog" ] && [ "$t" != host-float ]; then
        if grep '^[sq] ' "$log" | cmp -s - "$hostlog.sq"; then
            echo "  $t results are bit-identical to host-float's"
        else
            echo "  $t results differ from host-float's in $(grep '^[sq] ' "$log" | diff - "$hostlog.sq" | grep -c '^<') lines (allowed: rounding)"
        fi
    fi
}

IMG_CFLAGS="-std=c99 -Os -g -ffunction-sections -fdata-sections -ffreestanding \
    -fno-tree-loop-distribute-patterns -Wall -Wextra -Werror \
    -I$root/include -I$root/cross/board -I$data"

hostlog=$root/build-cross-host-float/test.log
if wanted host-float; then
    out=$root/build-cross-host-float
    mkdir -p "$out"
    # The float runtime on the host's own FPU: same IEEE binary32 arithmetic,
    # no emulator; separates float effects from target code generation.
    if cc -std=c99 -O2 -Wall -Wextra -Werror -I"$root/include" -I"$root/cross/board" -I"$data" \
        lib/rt/*.c cross/test/main.c cross/board/board_host.c -o "$out/test" 2>"$out/build.err"; then
        rc=0
        "$out/test" >"$hostlog" 2>&1 || rc=$?
        grep '^[sq] ' "$hostlog" >"$hostlog.sq" || true
        check_image host-float "$hostlog" "$rc"
    else
        result "FAIL host-float build:
$(sed 's/^/    /' "$out/build.err" | head -n 20)"
    fi
fi

for spec in cortex-m0:microbit:microbit.ld cortex-m3:mps2-an385:mps2.ld \
    cortex-m4f:mps2-an386:mps2.ld rv32imac:riscv32-virt:rv32-virt.ld; do
    t=${spec%%:*}
    rest=${spec#*:}
    board=${rest%%:*}
    ld=${rest#*:}
    wanted "$t" || continue
    ini=cross/$t.ini
    cc=$(cross_value "$ini" c)
    arch=$(cross_value "$ini" arch)
    # shellcheck disable=SC2100
    case $board in riscv32-virt) qemu=qemu-system-riscv32 ;; *) qemu=qemu-system-arm ;; esac
    ok=1
    have "$cc" || { missing "$cc"; ok=0; }
    have "$qemu" || { missing "$qemu"; ok=0; }
    [ "$ok" -eq 1 ] || continue

    bdir=$root/build-cross-$t
    out=$bdir/test-image
    mkdir -p "$out"
    if [ ! -f "$bdir/build.ninja" ]; then
        meson setup "$bdir" --cross-file "$ini" -Dwerror=true >"$out/setup.log" 2>&1 || {
            result "FAIL $t meson setup --cross-file $ini:
$(tail -n 20 "$out/setup.log" | sed 's/^/    /')"
            continue
        }
    fi
    if ! ninja -C "$bdir" >"$out/ninja.log" 2>&1; then
        result "FAIL $t runtime build (ninja -C $bdir):
$(tail -n 20 "$out/ninja.log" | sed 's/^/    /')"
        continue
    fi
    case $board in
        riscv32-virt) startup=cross/board/rv32_start.S ;;
        *) startup=cross/board/cortexm_startup.c ;;
    esac
    # shellcheck disable=SC2086
    if ! {
        $cc $arch $IMG_CFLAGS -c cross/test/main.c -o "$out/main.o" &&
            $cc $arch $IMG_CFLAGS -c cross/board/semihost.c -o "$out/semihost.o" &&
            $cc $arch $IMG_CFLAGS -c "$startup" -o "$out/startup.o" &&
            $cc $arch -nostdlib -nostartfiles -L cross/board -T "$ld" -Wl,--gc-sections \
                -Wl,-Map="$out/test.map" "$out/startup.o" "$out/main.o" "$out/semihost.o" \
                "$bdir/lib/rt/libmdpm_rt.a" -lgcc -o "$out/test.elf"
    } >"$out/build.log" 2>&1; then
        result "FAIL $t test image build:
$(head -n 20 "$out/build.log" | sed 's/^/    /')"
        continue
    fi
    rc=0
    cross/qemu-run.sh "$board" "$out/test.elf" >"$out/test.log" 2>"$out/qemu.err" || rc=$?
    check_image "$t" "$out/test.log" "$rc"

    # Once the top-level meson.build has subdir('cross'), its image runs
    # under `meson test` through the cross file's exe_wrapper as well.
    if grep -q "subdir('cross')" meson.build; then
        if meson test -C "$bdir" --print-errorlogs >"$out/meson-test.log" 2>&1; then
            result "PASS $t meson test (exe_wrapper of $ini)"
        else
            result "FAIL $t meson test (exe_wrapper of $ini):
$(grep -h -E '^ *[0-9]+/[0-9]+ .*(FAIL|TIMEOUT)|^FAIL ' "$out/meson-test.log" | sed 's/^ */    /' | awk '!seen[$0]++' | head -n 20)"
        fi
    fi
done

# ------------------------------------------------------- examples/firmware
# The copy-me firmware app must keep building: make it for Cortex-M4F and run it.
if wanted firmware; then
    ok=1
    have arm-none-eabi-gcc || { missing arm-none-eabi-gcc; ok=0; }
    have qemu-system-arm || { missing qemu-system-arm; ok=0; }
    have make || { missing make; ok=0; }
    for fwstore in pairs states; do
    [ "$ok" -eq 1 ] || break
    if [ "$ok" -eq 1 ]; then
        fw=$root/build-cross-firmware
        fwsrc=$data/grid_u16.mdpm
        if [ "$fwstore" = states ]; then
            fw=$root/build-cross-firmware-states
            fwsrc=$data/grid_u16_states.mdpm
        fi
        mkdir -p "$fw"
        if "$mdpm" export-c "$fwsrc" --name grid_metric -o "$fw/grid_metric.h" &&
            make -C examples/firmware BUILD="$fw" METRIC_DIR="$fw" MDPM_ROOT="$root" EXTRA_CFLAGS=-Werror >"$fw/make.log" 2>&1; then
            rc=0
            cross/qemu-run.sh mps2-an386 "$fw/firmware.elf" >"$fw/run.log" 2>"$fw/qemu.err" || rc=$?
            if [ "$rc" -eq 0 ] && grep -q '^next state to demonstrate: ' "$fw/run.log"; then
                result "PASS firmware ($fwstore store): examples/firmware builds and runs on cortex-m4f ($(arm-none-eabi-size "$fw/firmware.elf" | awk 'NR == 2 { print $1 + $2 " bytes flash, " $2 + $3 " bytes RAM" }'))"
            else
                result "FAIL firmware: examples/firmware exit status $rc
$(tail -n 10 "$fw/run.log" | sed 's/^/    /')"
            fi
        else
            result "FAIL firmware: make -C examples/firmware
$(tail -n 20 "$fw/make.log" 2>/dev/null | sed 's/^/    /')"
        fi
    fi
    done
fi

summary
