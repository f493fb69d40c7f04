# SPDX-License-Identifier: MIT
# The build's settings as a generated header (mdpm_config.h.in), not -D
# flags, so that a build of these files outside Meson fails at the missing
# header instead of reading MDPM_HAVE_THREADS as 0.
mdpm_conf = configuration_data()
mdpm_conf.set10('MDPM_HAVE_THREADS', thread_dep.found())
mdpm_config_h = configure_file(input : 'mdpm_config.h.in', output : 'mdpm_config.h',
  configuration : mdpm_conf)

# The compiler's front door is compile.c, with its table of solvers and
# what the wings share (solver.h: the problem, pool.c's threads and
# reporter).  The value-iteration wing's files (compile_int.h) are one
# translation unit, compile_all.c; each is listed for the build to track.
mdpm_compiler_parts = files('vi.c', 'lpterm.c', 'anchor.c', 'store.c', 'pass.c', 'checkpoint.c',
  'compile_int.h', 'solver.h')
# The policy-iteration solver's files (pi_int.h), likewise one unit, pi_all.c.
mdpm_pi_parts = files('pi.c', 'pi_rows.c', 'pi_jobs.c', 'pi_eval.c', 'pi_prepass.c', 'pi_ckpt.c', 'pi_int.h', 'ckpt_head.h')
mdpm_src = files('part.c', 'ctx.c', 'scan.c', 'model.c', 'model_build.c', 'pomdp.c', 'ground.c', 'compile.c', 'pool.c', 'compile_all.c', 'kantorovich.c', 'transport.c', 'pi_all.c', 'file.c', 'learn.c', 'learner.c', 'gen.c', 'text.c', 'ckpt_io.c')
# As lib/rt/meson.build: a static build is one static library, as always;
# shared or both, an internal static library of position-independent
# objects for the project's own programs (tools, tests, experiments and
# Python use mdpm__ internals), and the installed library of the same
# objects, exporting only the API (lib/libmdpm.map).
if get_option('default_library') == 'static'
  mdpm_lib = static_library('mdpm', mdpm_src, mdpm_config_h,
    include_directories : inc,
    dependencies : [glpk_dep, m_dep, thread_dep],
    extra_files : [mdpm_compiler_parts, mdpm_pi_parts],
    link_with : mdpm_rt_lib,
    install : get_option('install_c'))
  mdpm_int_lib = mdpm_lib
else
  mdpm_int_lib = static_library('mdpm_internal', mdpm_src, mdpm_config_h,
    include_directories : inc,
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
