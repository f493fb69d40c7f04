# SPDX-License-Identifier: MIT
# The Python package (docs/python.md): the C core _mdpm plus the pure-Python
# layer, laid out as build/python/mdpm/ so that PYTHONPATH=build/python works.
# The extension's files share _mdpm_int.h (one concern each: module, Model, MetricFile).
#
# Where `meson install` puts it: Meson's directory for the interpreter and
# prefix, unless the interpreter does not search it -- Debian's python3 with
# the default prefix /usr/local: Meson says /usr/local/lib/python3/dist-packages,
# python3 searches /usr/local/lib/python3.X/dist-packages -- then the
# directory under the prefix that the interpreter does search.  An explicit
# -Dpython.platlibdir=DIR (and a wheel build, whose directories python3
# searches) is left alone.
py_install_kw = {'subdir' : 'mdpm'}
if get_option('python.platlibdir') == '' and get_option('python.purelibdir') == ''
  py_where = run_command(py_inst, files('install_dir.py'), get_option('prefix'),
    py_inst.get_install_dir(), check : true).stdout().strip()
  if py_where.startswith('searched ')
    # Meson's own directory: python3 finds the package there
  elif py_where.startswith('use ')
    py_install_kw = {'install_dir' : py_where.substring(4) / 'mdpm'}
    message('the Python package installs into ' + py_where.substring(4) / 'mdpm' +
            ' (' + py_inst.get_install_dir() + ' is not on ' + py_inst.full_path() + '\'s sys.path)')
  else
    message('the Python package installs into ' + py_inst.get_install_dir() / 'mdpm' + ', which ' +
            py_inst.full_path() + ' does not search: set PYTHONPATH to ' + py_inst.get_install_dir() +
            ' or configure with -Dpython.platlibdir=DIR (docs/python.md)')
  endif
endif
py_ext = py_inst.extension_module('_mdpm', files('_mdpm.c', '_mdpm_model.c', '_mdpm_plan.c', '_mdpm_metric.c', '_mdpm_convert.c'),
  include_directories : [inc, include_directories('../../lib/host')],
  dependencies : [py_dep, glpk_dep, m_dep, thread_dep],
  link_with : [mdpm_int_lib, mdpm_rt_int_lib],
  install : true,
  kwargs : py_install_kw)
configure_file(input : '__init__.py', output : '__init__.py', copy : true)
# types (PEP 561): the C core's stub and the marker
foreach f : ['_mdpm.pyi', 'py.typed']
  configure_file(input : f, output : f, copy : true)
endforeach
# with the extension (platlib): the package is one directory, wherever it goes
if 'install_dir' in py_install_kw
  install_data(files('__init__.py', '_mdpm.pyi', 'py.typed'), install_dir : py_install_kw['install_dir'])
else
  py_inst.install_sources(files('__init__.py', '_mdpm.pyi', 'py.typed'), pure : false, subdir : 'mdpm')
endif
