# SPDX-License-Identifier: MIT
# cmocka_dep: the top-level meson.build (the 'tests' feature).

test_env = environment()
test_env.set('MDPM_TEST_DATA', meson.current_source_dir() / 'data')
test_env.set('MDPM', mdpm_exe.full_path())
test_env.set('MDPM_EXAMPLES', meson.project_source_root() / 'examples')

unit_tests = {
  'model' : files('test_model.c'),
  'ground' : files('test_ground.c'),
  'format' : files('test_format.c'),
  'states_bland' : files('test_states_bland.c'),
  'kantorovich' : files('test_kantorovich.c'),
  'transport' : files('test_transport.c'),
  'metric' : files('test_metric.c'),
  'pi' : files('test_pi.c'),
  'runtime' : files('test_runtime.c'),
  'learner' : files('test_learner.c'),
  'goals' : files('test_goals.c'),
  'learn' : files('test_learn.c'),
  'part' : files('test_part.c'),
  'threads' : files('test_threads.c'),
  'offs' : files('test_offs.c'),
  'setup' : files('test_setup.c'),
}

# `mdpm export-c` output, generated at build time, must compile and open.
fig1_mdpm = custom_target('fig1.mdpm',
  input : meson.project_source_root() / 'examples' / 'fig1.mdp',
  output : 'fig1.mdpm',
  command : [mdpm_exe, 'compile', '@INPUT@', '-o', '@OUTPUT@', '--precision', 'f32', '--quiet',
    '--gamma', '0.9'])
fig1_h = custom_target('fig1_metric.h',
  input : fig1_mdpm,
  output : 'fig1_metric.h',
  command : [mdpm_exe, 'export-c', '@INPUT@', '--name', 'fig1', '-o', '@OUTPUT@'])
test('export', executable('test_export', files('test_export.c'), fig1_h,
    include_directories : inc, dependencies : cmocka_dep, link_with : mdpm_rt_int_lib),
  timeout : 60)

foreach name, src : unit_tests
  exe = executable('test_' + name, src,
    include_directories : [inc, include_directories('../lib/host')],
    dependencies : [cmocka_dep, glpk_dep, m_dep, thread_dep],
    link_with : [mdpm_int_lib, mdpm_rt_int_lib])
  test(name, exe, env : test_env, timeout : 300)
endforeach

# The fast solver on every benchmark model (bench/bench_compile.c): its map
# checked against GLPK at every iteration on samples, D on samples, and fast
# against reference on every value at max-iter 2 where that takes seconds.
test('bench-models', executable('test_bench_models', files('test_bench_models.c'),
    include_directories : [inc, include_directories('../bench')],
    dependencies : [cmocka_dep, glpk_dep, m_dep, thread_dep],
    link_with : [mdpm_int_lib, mdpm_rt_int_lib]),
  env : test_env, timeout : 900, suite : 'slow')

sh = find_program('sh')
test('cli', sh, args : [files('cli_test.sh')], env : test_env, timeout : 300, is_parallel : false)
test('score', sh, args : [files('score_test.sh')], env : test_env, timeout : 300, is_parallel : false)
# the manual pages and the bash completion generated from the help texts
if is_variable('mdpm_man')
  test('man', sh, args : [files('man_test.sh'), mdpm_exe, meson.project_build_root() / 'tools' / 'man'],
    depends : mdpm_man, timeout : 120)
endif
# every hostile byte in every input of every command: nothing raw on a terminal
test('text', find_program('python3'), args : [files('text_test.py')], env : test_env, timeout : 900)
test('structure', find_program('/usr/bin/python3', 'python3'), args : [files('structure_test.py'), meson.project_source_root(), '--self-test'],
  timeout : 60)

# mdpm-mpi against mdpm compile on 1, 2 and 3 ranks, faults and resume
# (tests/mpi_test.sh); skipped, and saying so, without MPI.
mpi_env = test_env
mpi_env.set('MDPM_MPI', is_disabler(mdpm_mpi_exe) ? '' : mdpm_mpi_exe.full_path())
mpiexec = find_program('mpiexec', required : false)
mpi_env.set('MPIEXEC', mpiexec.found() ? mpiexec.full_path() : 'mpiexec')
test('mpi', sh, args : [files('mpi_test.sh')], env : mpi_env, timeout : 900, is_parallel : false)

# The independent reference (Python + SciPy's HiGHS): a second solver for the
# whole metric.  Debian's python3 has SciPy; a pyenv or venv python on PATH
# may not, so prefer the system one.
py = find_program('/usr/bin/python3', 'python3')
if run_command(py, '-c', 'import scipy, numpy', check : false).returncode() == 0
  test('classify', py, args : [files('ref/check_classify.py')], env : test_env, timeout : 120)
  test('reference', py, args : [files('ref/check_compile.py'), '--quick'], env : test_env,
    timeout : 600)
elif get_option('tests').enabled()
  error('the reference tests need SciPy: apt-get install python3-scipy (scripts/deps.sh test does this)')
else
  message('tests "classify" and "reference" SKIPPED: SciPy not found ' +
          '(apt-get install python3-scipy, or scripts/deps.sh test)')
endif

# One version everywhere: the macros, mdpm --version, the .pc files, Python
# (not under a sanitizer: python3 cannot load the instrumented extension
# without the ASan runtime preloaded, which the 'python' test arranges).
version_print = executable('version_print', files('version_print.c'), include_directories : inc)
version_py = py_ok and get_option('b_sanitize') == 'none'
test('version', sh, args : [files('version_test.sh'), meson.project_version(), mdpm_exe,
    version_print, meson.project_build_root(), meson.project_source_root(),
    version_py ? py_inst.full_path() : ''],
  depends : version_py ? [py_ext] : [], timeout : 60)

# A shared build's libraries export the API only (lib/libmdpm.map); the
# consumer test checks the installed ones of a default_library=both build.
if get_option('default_library') != 'static'
  dl_both = get_option('default_library') == 'both'
  test('symbols', sh, args : [files('symbols_test.sh'), meson.project_source_root() / 'include',
      dl_both ? mdpm_rt_lib.get_shared_lib() : mdpm_rt_lib,
      dl_both ? mdpm_lib.get_shared_lib() : mdpm_lib],
    timeout : 60)
endif

# The Python package as pip installs it (pyproject.toml, meson-python) into a
# venv, and python3 -m build's sdist and wheel (tests/pip_test.sh; exit 77,
# skipped, without venv/pip/meson-python/build).
pip_env = environment()
pip_env.set('MDPM', mdpm_exe.full_path())
test('pip', sh, args : [files('pip_test.sh'), meson.project_source_root(), meson.project_version(), '--build'],
  env : pip_env, suite : 'install', timeout : 300, is_parallel : false)

# docs/api.md is the C API as the headers document it: every public
# declaration with its Doxygen comment, @param for each parameter and
# @return for a value (scripts/api_doc.py --write regenerates the page).
test('api-doc', py, args : [files('../scripts/api_doc.py'), '--check', meson.project_source_root()],
  suite : 'docs', timeout : 30)

# mdpm as a subproject and as an installed library (pkg-config, and the
# CMake package: consumer_test.sh), and the runtime in firmware builds: a
# Meson subproject through a .wrap's [provide], CMake's add_subdirectory of
# lib/rt and find_package of a runtime-only install, native and Cortex-M4F
# (firmware_test.sh; exit 77 without arm-none-eabi-gcc or cmake).
test('consumer', sh, args : [files('consumer/consumer_test.sh'), meson.project_source_root()],
  suite : 'consumer', timeout : 300, is_parallel : false)
test('firmware-consumer', sh, args : [files('consumer/firmware_test.sh'), meson.project_source_root(),
    mdpm_exe],
  suite : 'consumer', timeout : 300, is_parallel : false)

# The runtime on emulated microcontrollers, compared with the host, and the
# size budgets (docs/targets.md).  'auto' registers them when every tool is
# installed; scripts/test (and so CI) says 'enabled', which makes a missing
# tool a configure error rather than a silently skipped test.
cross_tools = ['arm-none-eabi-gcc', 'riscv64-unknown-elf-gcc', 'qemu-system-arm',
               'qemu-system-riscv32', 'make']
cross_ok = true
foreach t : cross_tools
  if not find_program(t, required : get_option('cross_tests'), native : true).found()
    cross_ok = false
  endif
endforeach
if cross_ok and not get_option('cross_tests').disabled()
  test('cross', sh, args : [meson.project_source_root() / 'scripts' / 'cross-test.sh', '--require'],
    timeout : 900, is_parallel : false)
  test('size', sh, args : [meson.project_source_root() / 'scripts' / 'size-report.sh', '--require'],
    timeout : 600, is_parallel : false)
else
  message('cross compilers or QEMU missing: the on-target tests are not registered ' +
          '(scripts/deps.sh test installs them)')
endif
