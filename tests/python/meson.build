# The Python package's tests (pytest; docs/python.md).  Without the package
# (no Python headers or numpy) or without pytest the test is reported as
# skipped (exit 77) and says why, rather than passing.
py_test_env = environment()
py_test_env.set('MDPM', mdpm_exe.full_path())
py_test_env.set('MDPM_SOURCE_ROOT', meson.project_source_root())
if py_ok
  py_test_env.set('PYTHONPATH', meson.project_build_root() / 'python')
  test('python', py_inst, args : [files('run_pytest.py'), meson.current_source_dir()],
    env : py_test_env, depends : [py_ext, mdpm_exe], timeout : 900, is_parallel : false)
else
  test('python', find_program('sh'), args : ['-c',
      'echo "skipped: the Python package is not built (needs python3-dev and python3-numpy)"; exit 77'])
endif
