# SPDX-License-Identifier: MIT
# The library's version as a header (mdpm_version.h.in), from project()'s
# version, the only place it is written.
mdpm_version_parts = meson.project_version().split('.')
if mdpm_version_parts.length() != 3
  error('project() version must be MAJOR.MINOR.PATCH, not ' + meson.project_version())
endif
mdpm_version_conf = configuration_data()
mdpm_version_conf.set('MDPM_VERSION_MAJOR', mdpm_version_parts[0].to_int())
mdpm_version_conf.set('MDPM_VERSION_MINOR', mdpm_version_parts[1].to_int())
mdpm_version_conf.set('MDPM_VERSION_PATCH', mdpm_version_parts[2].to_int())
mdpm_version_conf.set('MDPM_VERSION_STRING', meson.project_version())
mdpm_version_h = configure_file(input : 'mdpm_version.h.in', output : 'mdpm_version.h',
  configuration : mdpm_version_conf,
  install : get_option('install_c'), install_dir : get_option('includedir') / 'mdpm')
