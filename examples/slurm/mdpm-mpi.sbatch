#!/bin/sh
# SPDX-License-Identifier: MIT
# mdpm-mpi.sbatch -- one metric compile over a Slurm allocation
# (docs/distributed.md).  Submit with:
#
#   sbatch examples/slurm/mdpm-mpi.sbatch MODEL OUT
#
# One rank per node and a thread per core keeps d*, the model and the
# per-rank fixed costs once per node; --threads is then the node's cores.
# Memory per node: docs/distributed.md's cost model (a 64x64 slippery grid
# on 16 nodes needs about 1 GB a node).  The job is checkpointed every 10
# iterations; resubmitting it with the same node count resumes (the file
# it writes is the same, byte for byte, as an uninterrupted run's).
#SBATCH --job-name=mdpm-mpi
#SBATCH --nodes=16
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=32
#SBATCH --mem=0
#SBATCH --time=04:00:00
#SBATCH --output=mdpm-mpi-%j.log
#SBATCH --signal=TERM@120
set -eu
model=${1:?usage: sbatch mdpm-mpi.sbatch MODEL OUT}
out=${2:?usage: sbatch mdpm-mpi.sbatch MODEL OUT}
# The checkpoints live beside OUT, on the shared file system every node
# sees: FILE.rR and FILE.rR.alt for rank R.
ckpt=$out.ckpt
# srun starts the ranks (with Debian's MPICH, Slurm's PMI: add --mpi=pmi2
# if your site does not default to it); `mpiexec -n "$SLURM_NTASKS"` inside
# the allocation works too.  SIGTERM (time limit, scancel) reaches every rank: the compile stops at
# once, OUT is left untouched, and the checkpoints stay for the next run.
exec srun --kill-on-bad-exit=1 mdpm-mpi compile "$model" -o "$out" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" --checkpoint "$ckpt" --checkpoint-every 10 --resume
