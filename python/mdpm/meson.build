# SPDX-License-Identifier: MIT
# The Python package (docs/python.md): the C core _mdpm plus the pure-Python
# layer, laid out as build/python/mdpm/ so that PYTHONPATH=build/python works.
# The extension's files share _mdpm_int.h (one concern each: module, Model, MetricFile).
py_ext = py_inst.extension_module('_mdpm', files('_mdpm.c', '_mdpm_model.c', '_mdpm_metric.c'),
  include_directories : [inc, include_directories('../../experiments')],
  dependencies : [py_dep, glpk_dep, m_dep, thread_dep],
  link_with : [xp_lib, mdpm_int_lib, mdpm_rt_int_lib],
  install : true,
  subdir : 'mdpm')
configure_file(input : '__init__.py', output : '__init__.py', copy : true)
py_inst.install_sources(files('__init__.py'), subdir : 'mdpm')
