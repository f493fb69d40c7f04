# SPDX-License-Identifier: MIT
mdpm_rt_src = files('metric.c', 'classify.c', 'crc32.c', 'strerror.c', 'states.c', 'learner.c')
mdpm_rt_lib = static_library('mdpm_rt', mdpm_rt_src,
  include_directories : inc,
  c_args : rt_args,
  install : true)
