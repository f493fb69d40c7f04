# SPDX-License-Identifier: MIT
# A firmware project that takes the mdpm runtime as a Meson subproject, the
# way docs/building.md tells a consumer to: subprojects/mdpm.wrap with
# `[provide] mdpm_rt = mdpm_rt_dep`, so dependency('mdpm_rt') needs no
# fallback argument, and runtime_only=true so that mdpm builds nothing
# else (no GLPK, no tools, no tests).  tests/consumer/firmware_test.sh
# builds it natively and with cross/cortex-m4f.ini, and adds app.c's
# fig1_metric.h and, for the Cortex-M4F, examples/firmware's board.c and
# linker script.
project('mdpm-firmware-consumer', 'c',
  default_options : ['c_std=c99', 'warning_level=2', 'werror=true'])
rt = dependency('mdpm_rt', version : '>=0.1', default_options : ['runtime_only=true'])
if host_machine.system() == 'none'
  app = executable('app', 'app.c', 'board.c',
    dependencies : rt,
    c_args : ['-ffreestanding'],
    link_args : ['-nostdlib', '-nostartfiles', '-T', meson.current_source_dir() / 'mps2-an386.ld',
                 '-Wl,--gc-sections', '-lgcc'],
    name_suffix : 'elf')
else
  app = executable('app', 'app.c', 'board_host.c', dependencies : rt)
endif
# Through the cross file's exe_wrapper (QEMU) in a cross build.
test('app', app)
