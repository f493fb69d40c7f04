# SPDX-License-Identifier: MIT
# The manual pages and the bash completion, generated from the --help texts
# (genman.sh; docs/cli.md is the long form).  The list of commands is
# written here because Meson wants the outputs up front; man_test.sh fails
# when it and `mdpm --help` disagree.
mdpm_man_cmds = ['compile', 'inspect', 'verify', 'dump', 'classify', 'query', 'score', 'export-c',
                 'convert', 'gen', 'solve', 'demo', 'experiment']
mdpm_man_pages = ['mdpm.1']
foreach c : mdpm_man_cmds
  mdpm_man_pages += 'mdpm-' + c + '.1'
endforeach
mdpm_man_dirs = []
foreach p : mdpm_man_pages
  mdpm_man_dirs += get_option('mandir') / 'man1'
endforeach
if not meson.is_cross_build()
  mdpm_man = custom_target('mdpm-man',
    output : mdpm_man_pages + ['mdpm'],
    command : [find_program('sh'), files('genman.sh'), mdpm_exe, '@OUTDIR@', meson.project_version()],
    depend_files : files('genman.sh'),
    build_by_default : true,
    install : true,
    install_dir : mdpm_man_dirs + [get_option('datadir') / 'bash-completion' / 'completions'])
endif
