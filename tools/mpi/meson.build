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
# The tool needs the library's compile of a part (mdpm_compile_part()),
# which lands with the compiler's split into files; until then it is not
# built and tests/mpi_test.sh says so.
if mpi_dep.found()
  message('MPI found; mdpm-mpi waits for mdpm_compile_part() in the library (docs/distributed.md)')
else
  message('no MPI implementation found: mdpm-mpi is not built (scripts/deps.sh test installs MPICH)')
endif
