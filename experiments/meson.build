# SPDX-License-Identifier: MIT
# experiment harness (docs/experiments.md, docs/results.md)
xp_lib = static_library('mdpm_xp', files('libxp.c', 'xpmain.c', 'xprun.c', 'xpout.c', 'xptable1.c', 'xpsweep.c', 'xpfig4.c', 'xpdefaults.c'),
  include_directories : [inc, host_inc],
  dependencies : [glpk_dep, m_dep, thread_dep],
  link_with : [mdpm_int_lib, mdpm_rt_int_lib])
if mdpm_tools
  test('xp-unit', executable('test_xp', files('test_xp.c'),
      include_directories : [inc, host_inc],
      dependencies : [glpk_dep, m_dep, thread_dep],
      link_with : [xp_lib, mdpm_int_lib, mdpm_rt_int_lib]),
    suite : 'experiments', timeout : 60)
endif
