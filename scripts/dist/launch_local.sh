#!/usr/bin/env bash
# Data-parallel training on one machine: N processes of the same reenact command, each told its
# place by the torchrun convention (RANK, WORLD_SIZE, MASTER_ADDR=127.0.0.1, MASTER_PORT) and given
# THREADS threads (default: the cores / N). Rank 0 writes the logs, checkpoints and the model; the
# others print to launch-rank<k>.log beside it. If one process fails, the others are stopped.
#
#   scripts/dist/launch_local.sh 2 build/pipeline/reenact train behavior --config C --data D -o m.pt
#   MASTER_PORT=29600 THREADS=1 scripts/dist/launch_local.sh 2 ...
# On a cluster, srun starts the processes instead (SLURM_PROCID, SLURM_NTASKS and the node list
# are read directly): srun -N 2 --ntasks-per-node=1 build/pipeline/reenact train behavior ...
set -uo pipefail
if [ $# -lt 2 ] || ! [[ $1 =~ ^[1-9][0-9]*$ ]]; then
  echo "usage: scripts/dist/launch_local.sh N REENACT_BINARY [global options] train behavior|appearance ..." >&2
  exit 2
fi
n=$1; shift
bin=$1; shift
threads=${THREADS:-$(( $(nproc) / n > 0 ? $(nproc) / n : 1 ))}
export WORLD_SIZE=$n MASTER_ADDR=127.0.0.1 MASTER_PORT=${MASTER_PORT:-29500} OMP_WAIT_POLICY=passive
logdir=${LOG_DIR:-.}
pids=()
for rank in $(seq 0 $((n - 1))); do
  if [ "$rank" -eq 0 ]; then
    RANK=0 "$bin" --threads "$threads" "$@" &
  else
    RANK=$rank "$bin" -q --threads "$threads" "$@" > "$logdir/launch-rank$rank.log" 2>&1 &
  fi
  pids+=($!)
done
status=0
# Wait for each; on the first failure stop the rest (they would wait for it forever).
while [ ${#pids[@]} -gt 0 ]; do
  wait -n "${pids[@]}"; rc=$?
  alive=()
  for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive+=("$p"); done
  if [ $rc -ne 0 ] && [ $status -eq 0 ]; then
    status=$rc
    echo "launch_local: a process exited with $rc; stopping the others" >&2
    for p in "${alive[@]}"; do kill "$p" 2>/dev/null; done
  fi
  pids=("${alive[@]}")
done
exit $status
