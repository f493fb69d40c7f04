# SPDX-License-Identifier: MIT
mdpm_exe = executable('mdpm', files('mdpm.c', 'cli.c', 'cmd_compile.c', 'cmd_metric.c', 'cmd_learn.c', 'cmd_export.c',
    'cmd_gen.c', 'cmd_convert.c', 'cmd_xp.c', 'cmd_score.c', 'layout.c'),
  include_directories : [inc, host_inc, include_directories('../experiments')],
  dependencies : [glpk_dep, m_dep, thread_dep],
  link_with : [xp_lib, mdpm_int_lib, mdpm_rt_int_lib],
  install : true)

# the quick Table 1 reproduction through the tool (experiments/check_table1.sh)
test('xp-table1-quick', find_program('sh'),
  args : [files('../experiments/check_table1.sh'), mdpm_exe],
  suite : 'experiments', timeout : 120, is_parallel : false)


# The manual pages and the bash completion (tools/man/).
subdir('man')
