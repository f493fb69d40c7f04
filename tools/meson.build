mdpm_exe = executable('mdpm', files('mdpm.c', 'cli.c', 'cmd_compile.c', 'cmd_metric.c', 'cmd_learn.c',
    'cmd_gen.c', 'cmd_score.c', 'layout.c', '../experiments/mdpm_exp.c'),
  include_directories : [inc, include_directories('../experiments')],
  c_args : ['-DMDPM_EXP_EMBED=1'],
  dependencies : [glpk_dep, m_dep, thread_dep],
  link_with : [xp_lib, mdpm_lib, mdpm_rt_lib],
  install : true)
