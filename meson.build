# SPDX-License-Identifier: MIT
project('mdpm', 'c',
  version : '0.1.0',
  license : 'MIT',
  meson_version : '>=0.60',
  default_options : ['c_std=c99', 'warning_level=2', 'buildtype=debugoptimized',
                     'default_library=static'])

cc = meson.get_compiler('c')
inc = include_directories('include')

# As a subproject (docs/building.md, "As a Meson subproject"), mdpm builds what
# the parent asks for and no more: the runtime, the host library unless
# runtime_only, and tests, tools, Python or MPI only when the parent enables
# them ('auto' means no there).  A bare-metal host (host_machine system
# 'none', as in cross/*.ini) has no libc for the host library: runtime only,
# and float unless rt_real says otherwise.  These are derived here rather
# than set in the cross files, whose [project options] would apply to a
# consumer's project, which has no such options.
mdpm_sub = meson.is_subproject()
mdpm_bare = host_machine.system() == 'none'
mdpm_runtime_only = get_option('runtime_only') or mdpm_bare
mdpm_rt_real = get_option('rt_real')
if mdpm_rt_real == 'auto'
  mdpm_rt_real = mdpm_bare ? 'float' : 'double'
endif
mdpm_tools = get_option('tools') == 'true' or (get_option('tools') == 'auto' and not mdpm_sub)

# ---------------------------------------------------------------- runtime
# The runtime depends on nothing: no GLPK, no libc allocation, no stdio.
rt_args = cc.get_supported_arguments('-ffreestanding')
# The runtime's arithmetic type (mdpm_real): double on hosts, float for
# microcontrollers without a double-precision FPU.  The define is part of the
# API, so it travels with the dependency and the pkg-config file.
rt_defs = mdpm_rt_real == 'double' ? ['-DMDPM_RT_DOUBLE=1'] : []
add_project_arguments(rt_defs, language : 'c')
subdir('include/mdpm')
# Shared libraries (default_library=shared or both) export the API only,
# through a linker version script; the soname's number is the major
# version (0: before 1.0, any release may change the ABI; NEWS.md says so).
mdpm_soversion = meson.project_version().split('.')[0]
mdpm_map = files('lib/libmdpm.map')
mdpm_map_args = []
if get_option('default_library') != 'static'
  mdpm_map_arg = '-Wl,--version-script=' + (meson.project_source_root() / 'lib' / 'libmdpm.map')
  if cc.has_link_argument(mdpm_map_arg)
    mdpm_map_args = [mdpm_map_arg]
  else
    warning('the linker takes no --version-script: the shared libraries export their internal symbols too')
  endif
endif
subdir('lib/rt')

# Consumers: dependency('mdpm_rt') / dependency('mdpm') with the subproject as
# fallback, or a .wrap whose [provide] names them (docs/building.md).
mdpm_rt_dep = declare_dependency(link_with : mdpm_rt_lib, include_directories : inc,
  compile_args : rt_defs, version : meson.project_version())
meson.override_dependency('mdpm_rt', mdpm_rt_dep)

pkg = import('pkgconfig')
if get_option('install_c')
  pkg.generate(mdpm_rt_lib,
    name : 'mdpm_rt',
    description : 'mdpm runtime: malloc-free MDP-metric classification from a metric file',
    extra_cflags : rt_defs,
    subdirs : [])
  install_headers('include/mdpm/mdpm_rt.h', 'include/mdpm/mdpm_format.h', subdir : 'mdpm')
endif

# The on-target test image (cross builds only; docs/targets.md).
if not mdpm_sub
  subdir('cross')
endif
# The CMake package (find_package(mdpm)); lib/rt/CMakeLists.txt is the other
# CMake route, add_subdirectory of the runtime's sources.
subdir('cmake')

if mdpm_runtime_only
  subdir_done()
endif

# ------------------------------------------------------------------- host
# GLPK ships no pkg-config file on Debian: look for the library and header.
glpk_dep = dependency('glpk', required : false)
if not glpk_dep.found()
  glpk_lib = cc.find_library('glpk', required : false)
  if not glpk_lib.found() or not cc.has_header('glpk.h')
    error('GLPK not found: install it with `apt-get install libglpk-dev` ' +
          '(the README\'s commands do this for you)')
  endif
  glpk_dep = declare_dependency(dependencies : glpk_lib)
endif
m_dep = cc.find_library('m', required : false)
thread_dep = dependency('threads', required : false)

subdir('lib/host')

mdpm_dep = declare_dependency(link_with : [mdpm_lib, mdpm_rt_lib], include_directories : inc,
  compile_args : rt_defs, version : meson.project_version())
meson.override_dependency('mdpm', mdpm_dep)

# The experiment harness's library (the Python package links it too); the
# programs only with the tools (-Dtools=auto, the default, builds them
# except in a subproject; the wheel says false).
py_feature = get_option('python').disable_auto_if(mdpm_sub)
if mdpm_tools or not py_feature.disabled()
  subdir('experiments')
endif
if mdpm_tools
  subdir('tools')
  subdir('tools/mpi')
  subdir('bench')
elif get_option('tests').enabled()
  error('the test suite runs the mdpm command: -Dtools=false needs -Dtests=disabled (or auto)')
endif

# ----------------------------------------------------------------- python
# The Python package (docs/python.md).  Prefer the Python Meson runs under
# (Debian's /usr/bin/python3, where apt puts numpy), then python3 on PATH; a
# Python without numpy or without headers is not one we can build for.
py_ok = false
if not py_feature.disabled()
  pymod = import('python')
  foreach cand : ['', 'python3']
    if not py_ok
      if cand == ''
        py_inst = pymod.find_installation(modules : ['numpy'], required : false)
      else
        py_inst = pymod.find_installation(cand, modules : ['numpy'], required : false)
      endif
      if py_inst.found()
        py_dep = py_inst.dependency(required : false)
        py_ok = py_dep.found()
      endif
    endif
  endforeach
  if not py_ok
    if py_feature.enabled()
      error('-Dpython=enabled needs Python 3 headers and numpy: apt-get install python3-dev python3-numpy')
    endif
    message('Python 3 with headers and numpy not found: the Python package is not built ' +
            '(scripts/deps.sh test installs it)')
  endif
endif
if py_ok
  subdir('python/mdpm')
endif


# The test suite: 'auto' (the default) builds it when CMocka is installed,
# and otherwise says so and leaves it out, so that a plain `meson setup
# build` works on a machine without the test tools; 'enabled' (scripts/test,
# CI) makes a missing tool an error.
tests_opt = get_option('tests').disable_auto_if(mdpm_sub)
cmocka_dep = dependency('cmocka', required : false)
if not cmocka_dep.found() and not tests_opt.disabled()
  cmocka_lib = cc.find_library('cmocka', required : false)
  if cmocka_lib.found() and cc.has_header('cmocka.h',
      prefix : '#include <stdarg.h>\n#include <stddef.h>\n#include <stdint.h>\n#include <setjmp.h>')
    cmocka_dep = declare_dependency(dependencies : cmocka_lib)
  endif
endif
if tests_opt.disabled()
  message('tests: not built (-Dtests=disabled)')
elif not mdpm_tools
  message('tests: not built (-Dtools=false: they run the mdpm command)')
elif not cmocka_dep.found()
  if tests_opt.enabled()
    error('CMocka not found: install it with `apt-get install libcmocka-dev` (or scripts/deps.sh test)')
  endif
  message('tests SKIPPED: CMocka not found, so `meson test` runs no unit tests ' +
          '(apt-get install libcmocka-dev, or scripts/deps.sh test)')
else
  subdir('tests')
  subdir('tests/fuzz')
  subdir('tests/python')
endif

if get_option('install_c')
  install_headers('include/mdpm/mdpm.h', 'include/mdpm/mdpm_part.h', subdir : 'mdpm')
  pkg.generate(mdpm_lib,
    name : 'mdpm',
    description : 'mdpm metric compiler: lax-bisimulation metrics of MDPs (needs GLPK)',
    libraries : [mdpm_rt_lib],
    libraries_private : ['-lglpk', '-lm'],
    extra_cflags : rt_defs)
endif
