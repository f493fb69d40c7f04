# SPDX-License-Identifier: MIT
# cross/meson.build -- the runtime's on-target test image, in cross builds.
#
# Hook it into the top-level meson.build right after subdir('lib/rt') (before
# the runtime_only subdir_done()):
#     subdir('cross')
# It does nothing in native builds.  In a build configured with one of the
# cross files here it builds `mdpm-test-image.elf` for the board named by the
# cross file's `mdpm_board` property and registers two tests:
#   image     the image itself, run through the cross file's exe_wrapper
#             (QEMU + semihosting); passes when its self-checks pass;
#   vs-host   cross/test/check.sh: runs the image with cross/qemu-run.sh and
#             compares every answer with the host's `mdpm classify/query`.
# The embedded metrics and the host's answers come from the host tool, found
# at build/tools/mdpm or on PATH; without it the image is skipped.

if not meson.is_cross_build()
  subdir_done()
endif
mdpm_board = meson.get_external_property('mdpm_board', '')
if mdpm_board == ''
  subdir_done()
endif

mdpm_host_tool = find_program('mdpm', native : true, required : false,
  dirs : [meson.project_source_root() / 'build' / 'tools'])
if not mdpm_host_tool.found()
  warning('cross/: the host tool `mdpm` was not found (build/tools/mdpm or PATH): ' +
          'the on-target test image is not built; build the host tool first')
  subdir_done()
endif

mdpm_cross_cases = custom_target('mdpm-cross-cases',
  output : 'cases.h',
  command : [find_program('sh', native : true), files('test/gen-cases.sh'), mdpm_host_tool,
             meson.project_source_root(), '@OUTDIR@'],
  depend_files : files('test/cases.txt', 'test/grid.demo', 'test/fig1.demo',
                       '../examples/grid.mdp', '../examples/fig1.mdp'))

if mdpm_board == 'riscv32-virt'
  mdpm_startup = files('board/rv32_start.S')
  mdpm_ld = 'rv32-virt.ld'
elif mdpm_board == 'microbit'
  mdpm_startup = files('board/cortexm_startup.c')
  mdpm_ld = 'microbit.ld'
else
  mdpm_startup = files('board/cortexm_startup.c')
  mdpm_ld = 'mps2.ld'
endif

mdpm_test_image = executable('mdpm-test-image',
  'test/main.c', 'board/semihost.c', mdpm_startup, mdpm_cross_cases,
  include_directories : [inc, include_directories('board')],
  c_args : ['-ffreestanding', '-fno-tree-loop-distribute-patterns'],
  link_with : mdpm_rt_int_lib,
  # -lgcc after the runtime: its float helpers on FPU-less cores.
  dependencies : declare_dependency(link_args : ['-lgcc']),
  link_args : ['-nostdlib', '-nostartfiles', '-L' + meson.current_source_dir() / 'board',
               '-T', mdpm_ld],
  link_depends : files('board' / mdpm_ld, 'board/cortexm.ld'),
  name_suffix : 'elf',
  install : false)

test('image', mdpm_test_image, suite : 'cross', timeout : 30)
test('vs-host', find_program('test/check.sh'),
  args : ['--run', mdpm_board, host_machine.cpu(), meson.current_build_dir(), mdpm_test_image],
  suite : 'cross', timeout : 30)
