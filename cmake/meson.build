# SPDX-License-Identifier: MIT
# The installed CMake package: find_package(mdpm) gives mdpm::mdpm_rt and,
# unless the build is runtime only, mdpm::mdpm (docs/building.md).  Written
# here with configure_file, from project()'s version and this build's
# settings, so no CMake is needed to build; every path in it is relative to
# the file's own location, so a staged or moved install (DESTDIR, a
# relocated prefix) still finds itself.
if not get_option('install_c')
  subdir_done()
endif
mdpm_cmake_dir = get_option('libdir') / 'cmake' / 'mdpm'
# From <prefix>/<libdir>/cmake/mdpm back up to the prefix; a libdir outside
# the prefix (absolute) cannot be relative, so it and the include directory
# are written as they are.
mdpm_cmake_up = []
foreach _c : mdpm_cmake_dir.split('/')
  if _c != ''
    mdpm_cmake_up += '..'
  endif
endforeach
mdpm_cmake_conf = configuration_data()
mdpm_cmake_conf.set('MDPM_VERSION', meson.project_version())
mdpm_cmake_conf.set('MDPM_SOVERSION', mdpm_soversion)
mdpm_cmake_conf.set('MDPM_REL_PREFIX', '/'.join(mdpm_cmake_up))
mdpm_cmake_conf.set('MDPM_LIBDIR', get_option('libdir'))
mdpm_cmake_conf.set('MDPM_INCLUDEDIR', get_option('includedir'))
mdpm_cmake_conf.set('MDPM_LIBRARY_KIND', get_option('default_library'))
mdpm_cmake_conf.set('MDPM_RT_DEFINES', mdpm_rt_real == 'double' ? 'MDPM_RT_DOUBLE=1' : '')
mdpm_cmake_conf.set('MDPM_RT_REAL', mdpm_rt_real)
mdpm_cmake_conf.set('MDPM_HOST', mdpm_runtime_only ? 'OFF' : 'ON')
mdpm_cmake_conf.set('MDPM_SIZEOF_VOID_P', cc.sizeof('void*'))
configure_file(input : 'mdpmConfig.cmake.in', output : 'mdpmConfig.cmake',
  configuration : mdpm_cmake_conf, install_dir : mdpm_cmake_dir)
configure_file(input : 'mdpmConfigVersion.cmake.in', output : 'mdpmConfigVersion.cmake',
  configuration : mdpm_cmake_conf, install_dir : mdpm_cmake_dir)
