# SPDX-License-Identifier: MIT
# The Python package's tests (pytest; docs/python.md).  Without the package
# (no Python headers or numpy) or without pytest the test is reported as
# skipped (exit 77) and says why, rather than passing.
py_test_env = environment()
py_test_env.set('MDPM', mdpm_exe.full_path())
py_test_env.set('MDPM_SOURCE_ROOT', meson.project_source_root())
# Under -Db_sanitize=address (scripts/sanitize.sh) an uninstrumented python3
# can load the instrumented extension only with the ASan runtime preloaded;
# leaks are not checked there (python3 itself does not free everything at
# exit; the C tests check the library's).
asan_rt = ''
if py_ok and get_option('b_sanitize').contains('address')
  r = run_command(cc, '-print-file-name=libasan.so', check : false)
  asan_rt = r.returncode() == 0 ? r.stdout().strip() : ''
  if asan_rt == '' or not import('fs').is_absolute(asan_rt)
    asan_rt = 'none'
  else
    py_test_env.set('LD_PRELOAD', asan_rt)
    py_test_env.set('ASAN_OPTIONS', 'detect_leaks=0:abort_on_error=1:halt_on_error=1')
    py_test_env.set('MDPM_PY_ASAN', '1')
  endif
endif
if py_ok and asan_rt == 'none'
  test('python', find_program('sh'), args : ['-c',
      'echo "skipped: no ASan runtime to preload into python3 for this -Db_sanitize build"; exit 77'])
elif py_ok
  py_test_env.set('PYTHONPATH', meson.project_build_root() / 'python')
  test('python', py_inst, args : [files('run_pytest.py'), meson.current_source_dir()],
    env : py_test_env, depends : [py_ext, mdpm_exe], timeout : 900, is_parallel : false)
else
  test('python', find_program('sh'), args : ['-c',
      'echo "skipped: the Python package is not built (needs python3-dev and python3-numpy)"; exit 77'])
endif
