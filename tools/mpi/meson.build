# SPDX-License-Identifier: MIT
# mdpm-mpi: the metric compile over MPI ranks (docs/distributed.md).  Only
# this tool links MPI; the library's side (mdpm_part.h) is MPI-free.
# Meson's 'mpi' finds Open MPI and an mpicc it can query; Debian's MPICH it
# finds through its pkg-config file.
mpi_dep = dependency('', required : false)
if not get_option('mpi').disabled()
  mpi_dep = dependency('mpi', language : 'c', required : false)
  if not mpi_dep.found()
    mpi_dep = dependency('mpich', required : get_option('mpi'))
  endif
endif
mdpm_mpi_exe = disabler()
if mpi_dep.found()
  mdpm_mpi_exe = executable('mdpm-mpi', files('mdpm_mpi.c', '../cli.c', '../cmd_compile.c'),
    include_directories : [inc, include_directories('..')],
    dependencies : [mpi_dep, glpk_dep, m_dep, thread_dep],
    link_with : [mdpm_int_lib, mdpm_rt_int_lib],
    install : true)
elif get_option('mpi').disabled()
  message('mdpm-mpi is not built (-Dmpi=disabled)')
else
  message('no MPI implementation found: mdpm-mpi is not built (scripts/deps.sh test installs MPICH)')
endif
