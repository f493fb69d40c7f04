# SPDX-License-Identifier: MIT
# fuzz harnesses and corpus replay (tests/fuzz/README.md)
#
# Each harness builds here as a plain corpus-replay program (no libFuzzer) and
# runs as an ordinary test over its seed corpus in corpus/<reader>/.
# scripts/fuzz.sh builds the same sources as libFuzzer targets with clang.
fuzz_corpus = meson.current_source_dir() / 'corpus'

fuzz_harnesses = {
  'model' : files('fuzz_model.c'),
  'demo' : files('fuzz_demo.c'),
  'ground' : files('fuzz_ground.c'),
  'metric' : files('fuzz_metric.c'),
}
foreach name, src : fuzz_harnesses
  exe = executable('fuzz_' + name, src,
    include_directories : inc,
    dependencies : [glpk_dep, m_dep, thread_dep],
    link_with : [mdpm_int_lib, mdpm_rt_int_lib])
  test('fuzz-replay-' + name, exe, args : [fuzz_corpus / name], suite : 'fuzz', timeout : 60)
endforeach

# The metric-file loader again, on the runtime as microcontrollers build it:
# mdpm_real = float (meson option rt_real=float), no host library.
fuzz_rt_float_args = ['-UMDPM_RT_DOUBLE'] + cc.get_supported_arguments('-ffreestanding')
fuzz_rt_float = static_library('fuzz_mdpm_rt_float',
  files('../../lib/rt/metric.c', '../../lib/rt/classify.c', '../../lib/rt/crc32.c',
        '../../lib/rt/strerror.c', '../../lib/rt/states.c', '../../lib/rt/learner.c',
        '../../lib/rt/goals.c'),
  include_directories : inc,
  c_args : fuzz_rt_float_args)
test('fuzz-replay-metric-float',
  executable('fuzz_metric_float', files('fuzz_metric.c'),
    include_directories : inc,
    c_args : ['-UMDPM_RT_DOUBLE', '-DMDPM_FUZZ_RT_ONLY'],
    dependencies : m_dep,
    link_with : fuzz_rt_float),
  args : [fuzz_corpus / 'metric'], suite : 'fuzz', timeout : 60)

# The demonstration reader's name lookup must stay fast (README.md).
test('fuzz-demo-lookup-time',
  executable('demo_lookup_time', files('demo_lookup_time.c'),
    include_directories : inc,
    dependencies : [glpk_dep, m_dep, thread_dep],
    link_with : [mdpm_int_lib, mdpm_rt_int_lib]),
  args : ['2000', '200'], suite : 'fuzz', timeout : 60)
