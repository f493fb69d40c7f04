mdpm_src = files('part.c', 'ctx.c', 'model.c', 'ground.c', 'compile.c', 'kantorovich.c', 'transport.c', 'file.c', 'learn.c', 'gen.c', 'text.c')
mdpm_lib = static_library('mdpm', mdpm_src,
  include_directories : inc,
  dependencies : [glpk_dep, m_dep, thread_dep],
  c_args : thread_args,
  link_with : mdpm_rt_lib,
  install : true)
