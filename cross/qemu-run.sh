#!/bin/sh
# SPDX-License-Identifier: MIT
# qemu-run.sh BOARD IMAGE.elf -- run a bare-metal test image under QEMU.
#
# Semihosting output goes to stdout; the guest's exit status (SYS_EXIT_EXTENDED)
# becomes ours.  A hang is killed after ${MDPM_QEMU_TIMEOUT:-10} s (status 124).
# BOARD: mps2-an385 (Cortex-M3), mps2-an386 (Cortex-M4F), microbit (Cortex-M0),
#        riscv32-virt (RV32, -M virt -bios none).
set -eu
if [ $# -lt 2 ]; then
    echo "usage: $0 BOARD IMAGE.elf" >&2
    exit 2
fi
board=$1
image=$2
case $board in
    mps2-an385 | mps2-an386 | microbit) qemu=qemu-system-arm machine="-M $board" ;;
    riscv32-virt) qemu=qemu-system-riscv32 machine="-M virt -bios none" ;;
    *)
        echo "$0: unknown board '$board'" >&2
        exit 2
        ;;
esac
# shellcheck disable=SC2086
exec timeout --foreground -k 2 "${MDPM_QEMU_TIMEOUT:-10}" "$qemu" $machine \
    -display none -monitor none -serial none -nodefaults \
    -chardev stdio,id=sh0 \
    -semihosting-config enable=on,target=native,chardev=sh0 \
    -kernel "$image"
