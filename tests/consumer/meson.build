# SPDX-License-Identifier: MIT
# A project that uses mdpm the two ways the README promises: as a Meson
# subproject (runtime only, float, as firmware would) and, in
# consumer_test.sh, through the installed pkg-config files.
project('mdpm-consumer', 'c', default_options : ['c_std=c99', 'warning_level=2', 'werror=true'])
rt = dependency('mdpm_rt', fallback : ['mdpm', 'mdpm_rt_dep'])
exe = executable('consumer', 'consumer.c', dependencies : rt)
test('consumer', exe)
