#!/bin/sh
# SPDX-License-Identifier: MIT
# run.sh METRIC [MORE...] -- instructions to open each metric and classify
# every state from a 20-sample demonstration on Cortex-M4F (QEMU mps2-an386,
# -icount shift=0), with cross/timing/time_classify.c.  Uses the runtime of
# build-cross-cortex-m4f (scripts/cross-test.sh builds it) and build/tools/mdpm.
set -eu
cd "$(dirname "$0")/../.."
root=$PWD
out=$root/build-cross-timing
mkdir -p "$out"
for f in "$@"; do
    build/tools/mdpm export-c "$f" --name timed_metric -o "$out/timed_metric.h"
    arch="-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard"
    # shellcheck disable=SC2086
    arm-none-eabi-gcc $arch -std=c99 -Os -ffunction-sections -fdata-sections -ffreestanding \
        -fno-tree-loop-distribute-patterns -I include -I cross/board -I "$out" \
        -nostdlib -nostartfiles -L cross/board -T mps2.ld -Wl,--gc-sections \
        cross/board/cortexm_startup.c cross/board/semihost.c cross/timing/time_classify.c \
        build-cross-cortex-m4f/lib/rt/libmdpm_rt.a -lgcc -o "$out/time.elf"
    echo "== $f ($(wc -c <"$f") bytes)"
    timeout 600 qemu-system-arm -M mps2-an386 -icount shift=0 -display none -monitor none -serial none \
        -nodefaults -chardev stdio,id=sh0 -semihosting-config enable=on,target=native,chardev=sh0 \
        -kernel "$out/time.elf"
done
