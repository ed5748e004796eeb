#!/usr/bin/env bash
# Data-parallel training on this machine: `reenact train behavior` (configs/behavior/cpu.yaml,
# CMU dataset, EPOCHS epochs) as 1 process x 2 threads and as 2 processes x 1 thread over Gloo on
# loopback; training samples per second (from the epochs' own timings) and rank 0's all-reduce
# time per step.   bench/ddp_bench.sh      (EPOCHS default 3)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${REENACT_BUILD_DIR:-$root/build}
reenact=$build/pipeline/reenact
epochs=${EPOCHS:-3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export OMP_WAIT_POLICY=passive
"$reenact" -q dataset build --config "$root/configs/motion/cmu.yaml" --data-root "${REENACT_TEST_DATA:-$root/../shared/data}" \
  -o "$work/cmu.npz" > /dev/null
windows=$(/usr/bin/python3 -c "import numpy as n; print(n.load('$work/cmu.npz')['train'].shape[0])")
batch=$(awk '/^  batch:/ { print $2; exit }' "$root/configs/behavior/cpu.yaml")
args=(train behavior --config "$root/configs/behavior/cpu.yaml" --data "$work/cmu.npz" --epochs "$epochs")
"$reenact" --threads 2 "${args[@]}" -o "$work/one.pt" 2> "$work/one.log"
(cd "$work" && MASTER_PORT=29571 THREADS=1 "$root/scripts/dist/launch_local.sh" 2 "$reenact" "${args[@]}" -o "$work/two.pt" \
  2> "$work/two.log")
# Seconds of the epochs after the first (warm-up), from the CSV logs.
rate() { awk -F, -v w="$windows" 'NR > 2 { s += $NF; n++ } END { printf "%.0f", w * n / s }' "$1"; }
steps=$(( (windows + batch - 1) / batch * epochs ))
reduce=$(grep -o 'all-reduces, [0-9.]* s' "$work/two.log" | awk '{ print $2 }')
calls=$(grep -o '[0-9]* all-reduces' "$work/two.log" | awk '{ print $1 }')
read -r load _ < /proc/loadavg
echo "load average at the end: $load; $windows training windows, batch $batch, $epochs epochs ($steps steps)"
echo
echo "| run | samples/s | all-reduce per step (rank 0) |"
echo "|---|---|---|"
echo "| 1 process x 2 threads | $(rate "$work/one.csv") | - |"
awk -v r="$reduce" -v s="$steps" -v c="$calls" -v rate="$(rate "$work/two.csv")" 'BEGIN {
  printf "| 2 processes x 1 thread (Gloo, loopback) | %s | %.1f ms (%d all-reduces per step) |\n", rate, 1000 * r / s, c / s }'
