# SPDX-License-Identifier: MIT
# The build's settings as a generated header (mdpm_config.h.in), not -D
# flags, so that a build of these files outside Meson fails at the missing
# header instead of reading MDPM_HAVE_THREADS as 0.
mdpm_conf = configuration_data()
mdpm_conf.set10('MDPM_HAVE_THREADS', thread_dep.found())
mdpm_config_h = configure_file(input : 'mdpm_config.h.in', output : 'mdpm_config.h',
  configuration : mdpm_conf)

# The rooms of the host library (docs/architecture.md, "The tree"), lowest
# first; a room's files include headers of their own room and of rooms
# before it, never after (tests/structure_test.py checks):
#   base/    the context, arenas, diagnostics, text and the lexer (scan.h)
#   model/   models: the Cassandra reader, builders, the writer, generators
#   metric/  the compiler: the front door (compile.c), its table of solvers
#            and what the wings share (solver.h: the problem, pool.c's
#            threads and reporter), the ground distance, distributions and
#            transport LPs; its wings metric/vi/ and metric/pi/
#   file/    the metric file: encoder, states store, writers, reader
#   plan/    planning on a known MDP: value iteration, rewards, demonstrations
#   learn/   learning from demonstration (learn.c) and the learner
# The includes name the room: "base/internal.h", "metric/solver.h".
host_inc = include_directories('.')
# The value-iteration wing's files (metric/vi/vi_int.h) are one
# translation unit, metric/vi/vi_all.c; each is listed for the build to track.
mdpm_compiler_parts = files('metric/vi/vi.c', 'metric/vi/lpterm.c', 'metric/vi/anchor.c',
  'metric/vi/prog.c', 'metric/vi/pass.c', 'metric/vi/checkpoint.c', 'metric/vi/vi_int.h',
  'metric/solver.h')
# The policy-iteration wing's files (metric/pi/pi_int.h), likewise one unit,
# metric/pi/pi_all.c.
mdpm_pi_parts = files('metric/pi/pi.c', 'metric/pi/pi_rows.c', 'metric/pi/pi_jobs.c',
  'metric/pi/pi_eval.c', 'metric/pi/pi_prepass.c', 'metric/pi/pi_ckpt.c', 'metric/pi/pi_int.h',
  'metric/ckpt_head.h')
mdpm_src = files(
  'base/ctx.c', 'base/text.c', 'base/scan.c',
  'model/model.c', 'model/decl.c', 'model/parse.c', 'model/model_build.c', 'model/pomdp.c', 'model/gen.c',
  'metric/compile.c', 'metric/problem.c', 'metric/pool.c', 'metric/ground.c', 'metric/dist.c', 'metric/lp.c',
  'metric/transport.c', 'metric/part.c', 'metric/ckpt_io.c',
  'metric/vi/vi_all.c', 'metric/pi/pi_all.c',
  'file/encode.c', 'file/states_store.c', 'file/atomic.c', 'file/writer.c', 'file/read.c',
  'plan/plan.c',
  'learn/demo.c', 'learn/sigma.c', 'learn/learn.c', 'learn/learner.c', 'learn/learner_file.c')
# As lib/rt/meson.build: a static build is one static library, as always;
# shared or both, an internal static library of position-independent
# objects for the project's own programs (tools, tests, experiments and
# Python use mdpm__ internals), and the installed library of the same
# objects, exporting only the API (lib/libmdpm.map).
if get_option('default_library') == 'static'
  mdpm_lib = static_library('mdpm', mdpm_src, mdpm_config_h,
    include_directories : [inc, host_inc],
    dependencies : [glpk_dep, m_dep, thread_dep],
    extra_files : [mdpm_compiler_parts, mdpm_pi_parts],
    link_with : mdpm_rt_lib,
    install : get_option('install_c'))
  mdpm_int_lib = mdpm_lib
else
  mdpm_int_lib = static_library('mdpm_internal', mdpm_src, mdpm_config_h,
    include_directories : [inc, host_inc],
    dependencies : [glpk_dep, m_dep, thread_dep],
    extra_files : [mdpm_compiler_parts, mdpm_pi_parts],
    link_with : mdpm_rt_int_lib,
    pic : true,
    install : false)
  mdpm_lib = library('mdpm',
    objects : mdpm_int_lib.extract_all_objects(recursive : false),
    dependencies : [glpk_dep, m_dep, thread_dep],
    link_with : mdpm_rt_lib,
    link_args : mdpm_map_args,
    link_depends : mdpm_map,
    version : meson.project_version(),
    soversion : mdpm_soversion,
    install : get_option('install_c'))
endif
