#!/usr/bin/env bash
# Data-parallel training on this machine: `reenact train behavior` (configs/behavior/cpu.yaml, CMU
# dataset, EPOCHS epochs) and `reenact train appearance` (configs/appearance/cpu.yaml at 128², the
# aerobics clip, STEPS steps) as 1 process x 2 threads and as 2 processes x 1 thread over Gloo on
# loopback; training samples per second (from the runs' own logs, warm-up excluded) and rank 0's
# all-reduce time per step (waiting for the other rank included).
#   bench/ddp_bench.sh                     (EPOCHS default 3, STEPS default 50)
#   MODELS=appearance bench/ddp_bench.sh   (one of them)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${REENACT_BUILD_DIR:-$root/build}
reenact=$build/pipeline/reenact
data_root=${REENACT_TEST_DATA:-$root/../shared/data}
epochs=${EPOCHS:-3}
steps=${STEPS:-50}
models=${MODELS:-behavior appearance}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export OMP_WAIT_POLICY=passive
rows=()

# $1 log -> "seconds calls" of rank 0's all-reduces
reduce() { grep -o '[0-9]* all-reduces, [0-9.]* s' "$1" | awk '{ print $3, $1 }'; }

if [[ " $models " == *" behavior "* ]]; then
  "$reenact" -q dataset build --config "$root/configs/motion/cmu.yaml" --data-root "$data_root" -o "$work/cmu.npz" > /dev/null
  windows=$(/usr/bin/python3 -c "import numpy as n; print(n.load('$work/cmu.npz')['train'].shape[0])")
  batch=$(awk '/^  batch:/ { print $2; exit }' "$root/configs/behavior/cpu.yaml")
  args=(train behavior --config "$root/configs/behavior/cpu.yaml" --data "$work/cmu.npz" --epochs "$epochs")
  "$reenact" --threads 2 "${args[@]}" -o "$work/b1.pt" 2> "$work/b1.log"
  (cd "$work" && MASTER_PORT=29571 THREADS=1 "$root/scripts/dist/launch_local.sh" 2 "$reenact" "${args[@]}" -o "$work/b2.pt" \
    2> "$work/b2.log")
  # Seconds of the epochs after the first (warm-up), from the CSV logs.
  rate() { awk -F, -v w="$windows" 'NR > 2 { s += $NF; n++ } END { printf "%.0f", w * n / s }' "$1"; }
  nsteps=$(( (windows + batch - 1) / batch * epochs ))
  read -r secs calls < <(reduce "$work/b2.log")
  rows+=("| behavior (CMU, $windows windows, batch $batch, $epochs epochs) | $(rate "$work/b1.csv") | $(rate "$work/b2.csv") | $(awk -v r="$secs" -v s="$nsteps" -v c="$calls" 'BEGIN { printf "%.1f ms (%d per step)", 1000 * r / s, c / s }') |")
fi

if [[ " $models " == *" appearance "* ]]; then
  "$reenact" -q appearance dataset "$data_root/videos/romp_sample_video2_aerobics.mp4" --size 128 -o "$work/aerobics.npz"
  batch=$(awk '/^  batch:/ { print $2; exit }' "$root/configs/appearance/cpu.yaml")
  args=(train appearance --config "$root/configs/appearance/cpu.yaml" --data "$work/aerobics.npz" --steps "$steps")
  "$reenact" --threads 2 "${args[@]}" -o "$work/a1.pt" 2> "$work/a1.log"
  (cd "$work" && MASTER_PORT=29573 THREADS=1 "$root/scripts/dist/launch_local.sh" 2 "$reenact" "${args[@]}" -o "$work/a2.pt" \
    2> "$work/a2.log")
  # Samples per second between the first record (step 25: warm-up before it) and the last; a
  # record's time is taken before its held-out evaluation.
  rate() { awk -F, -v b="$batch" 'NR == 2 { s0 = $NF; t0 = $1 } NR > 2 { s1 = $NF; t1 = $1 } END { printf "%.1f", b * (t1 - t0) / (s1 - s0) }' "$1"; }
  read -r secs calls < <(reduce "$work/a2.log")
  rows+=("| appearance (aerobics 128², batch $batch, $steps steps) | $(rate "$work/a1.csv") | $(rate "$work/a2.csv") | $(awk -v r="$secs" -v s="$steps" -v c="$calls" 'BEGIN { printf "%.1f ms (%d per step)", 1000 * r / s, c / s }') |")
fi

read -r load _ < /proc/loadavg
echo "load average at the end: $load"
echo
echo "| model | samples/s, 1 process x 2 threads | samples/s, 2 processes x 1 thread (Gloo, loopback) | all-reduce per step (rank 0) |"
echo "|---|---|---|---|"
printf '%s\n' "${rows[@]}"
