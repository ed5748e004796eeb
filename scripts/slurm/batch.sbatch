#!/bin/bash
# One shard of a `reenact batch` job list per Slurm array task. Submit with as many tasks as
# shards; each task takes rows I, I+N, ... (I = its index from the array's first, N = the count),
# and all of them share OUTDIR (status.jsonl is appended under a lock). Resubmit the same array
# after a failure or a cancel: finished jobs are skipped, the rest run.
#
#   sbatch --array=0-3 scripts/slurm/batch.sbatch jobs.csv renders/
#   sbatch --array=0-15 --cpus-per-task=4 --mem=8G scripts/slurm/batch.sbatch jobs.csv renders/
#
# REENACT: the reenact binary (default: reenact on PATH, else build/pipeline/reenact beside this
# script's repository). Extra arguments after OUTDIR go to `reenact batch` (e.g. --jobs 2).
#
# The cache (pose tracks, clean plates, fitted appearance models; $XDG_CACHE_HOME/reenact, else
# ~/.cache/reenact) should be one folder every task sees, so that each person is tracked and fitted
# once for the whole array: the home directory on the cluster's shared file system does it (the
# default), or `export XDG_CACHE_HOME=/shared/project/cache` before sbatch (the environment is passed
# on). Tasks that need the same entry coordinate through flock(2) lock files beside it: one fits,
# the others wait (their log says for whom) and reuse it; a task killed or cancelled mid-fit frees
# its lock, and the next resumes from the checkpoint. Linux's NFS client turns flock into NFS byte
# range locks (NLM for NFSv3, native in NFSv4), arbitrated by the server — unless the home is
# mounted with `nolock` or `local_lock=flock|all` (see `mount | grep nfs`): then locks hold only
# within a node, silently, and two nodes may fit the same person at once (each writes a whole model
# by rename, so the cache stays consistent; the work is done twice). A file system that refuses
# locks makes the task fail naming the lock file. A node-local cache instead
# (XDG_CACHE_HOME=/tmp/...) works too, but fits each person once per node, not once in all.
#SBATCH --job-name=reenact-batch
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --output=reenact-batch-%A_%a.out
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: sbatch --array=0-N scripts/slurm/batch.sbatch JOBS.csv OUTDIR [reenact batch options]" >&2
  exit 2
fi
csv=$1 out=$2
shift 2
repo=$(cd "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/../.." 2>/dev/null && pwd || true)
# sbatch runs a copy of this script from the spool: SLURM_SUBMIT_DIR is where it was submitted.
if [ -z "${REENACT:-}" ]; then
  if command -v reenact >/dev/null; then REENACT=reenact
  elif [ -x "${SLURM_SUBMIT_DIR:-.}/build/pipeline/reenact" ]; then REENACT=${SLURM_SUBMIT_DIR:-.}/build/pipeline/reenact
  else REENACT=$repo/build/pipeline/reenact
  fi
fi
# The cores Slurm gave this task; OpenMP threads must not spin on shared nodes.
export OMP_WAIT_POLICY=passive
exec "$REENACT" -q --threads "${SLURM_CPUS_PER_TASK:-1}" batch "$csv" -o "$out" "$@"
