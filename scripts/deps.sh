#!/bin/sh
# SPDX-License-Identifier: MIT
# deps.sh -- install the Debian packages mdpm needs, if any are missing.
# Usage: scripts/deps.sh [build|test]   (test adds what the test suite needs)
# Runs apt-get as root (directly, or through sudo when not root).
set -eu
want="gcc libc6-dev meson ninja-build pkg-config libglpk-dev"
if [ "${1:-build}" = test ]; then
    want="$want libcmocka-dev python3 python3-dev python3-numpy python3-scipy python3-pytest"
    # the Python package as pip and build make it (tests/pip_test.sh; patchelf
    # is what meson-python asks python3 -m build for)
    want="$want python3-venv python3-pip python3-mesonpy python3-build patchelf"
    # the Python walk-through's plot (examples/walkthrough.py); scikit-learn
    # and joblib for MetricClassifier's and pickling's tests
    want="$want python3-matplotlib python3-sklearn"
    # the manual pages' test renders them (tests/man_test.sh)
    want="$want groff-base bsdextrautils"
    # mdpm-mpi and its test (docs/distributed.md); MPICH runs as root
    # without flags, which CI needs
    want="$want mpich libmpich-dev"
    # the runtime on microcontrollers: cross compilers, QEMU (docs/targets.md)
    want="$want make gcc-arm-none-eabi gcc-riscv64-unknown-elf qemu-system-arm qemu-system-misc"
fi
missing=""
for p in $want; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
echo "deps.sh: installing:$missing" >&2
if [ "$(id -u)" -eq 0 ]; then SUDO=""; else SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
# shellcheck disable=SC2086
$SUDO apt-get install -y -qq --no-install-recommends $missing >/dev/null
