# SPDX-License-Identifier: MIT
bench_runtime = executable('bench_runtime', files('bench_runtime.c'),
  include_directories : inc,
  dependencies : [glpk_dep, m_dep, thread_dep],
  link_with : [mdpm_int_lib, mdpm_rt_int_lib])
benchmark('runtime', bench_runtime, timeout : 300)

bench_compile = executable('bench_compile', files('bench_compile.c'),
  include_directories : inc,
  dependencies : [glpk_dep, m_dep, thread_dep],
  link_with : [mdpm_int_lib, mdpm_rt_int_lib])
benchmark('compile', bench_compile, args : ['--budget', '20'], timeout : 3600)

# learning quality (docs/results.md): bench_learn sigma|query
bench_learn = executable('bench_learn', files('bench_learn.c'),
  include_directories : [inc, host_inc, include_directories('../experiments')],
  dependencies : [glpk_dep, m_dep, thread_dep],
  link_with : [xp_lib, mdpm_int_lib, mdpm_rt_int_lib])
