# SPDX-License-Identifier: MIT
mdpm_rt_src = files('metric.c', 'classify.c', 'crc32.c', 'strerror.c', 'states.c', 'learner.c',
  'goals.c')
# default_library=static (the default, and every cross build): one static
# library, built exactly as always.  shared or both: the objects are built
# once, position-independent, into an internal static library that the
# project's own programs link (mdpm_rt_int_lib), and the installed library
# is made of the same objects, exporting only the API (lib/libmdpm.map).
if get_option('default_library') == 'static'
  mdpm_rt_lib = static_library('mdpm_rt', mdpm_rt_src,
    include_directories : inc,
    c_args : rt_args,
    install : get_option('install_c'))
  mdpm_rt_int_lib = mdpm_rt_lib
else
  mdpm_rt_int_lib = static_library('mdpm_rt_internal', mdpm_rt_src,
    include_directories : inc,
    c_args : rt_args,
    pic : true,
    install : false)
  mdpm_rt_lib = library('mdpm_rt',
    objects : mdpm_rt_int_lib.extract_all_objects(recursive : false),
    link_args : mdpm_map_args,
    link_depends : mdpm_map,
    version : meson.project_version(),
    soversion : mdpm_soversion,
    install : get_option('install_c'))
endif
