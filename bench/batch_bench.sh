#!/usr/bin/env bash
# What `reenact batch` adds per job: N short pose jobs (a 10-frame cut of the demo walk, lite
# landmark model, 1 thread each) run by a shell loop calling reenact once per job, by
# `reenact batch --jobs 1`, and by `reenact batch --jobs 2`; median of REPEATS runs of each.
#   bench/batch_bench.sh [N]     (default 8 jobs; REPEATS default 3)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${REENACT_BUILD_DIR:-$root/build}
reenact=$build/pipeline/reenact
n=${1:-8} repeats=${REPEATS:-3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
ffmpeg -v error -y -i "$root/demo/source_walk.mp4" -frames:v 10 -c:v libx264 -crf 18 "$work/clip.mp4"
echo "id,command,video,model" > "$work/jobs.csv"
for i in $(seq "$n"); do echo "j$i,pose,clip.mp4,lite" >> "$work/jobs.csv"; done
export OMP_WAIT_POLICY=passive
now() { date +%s.%N; }
median() { sort -g | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'; }
loop() {
  rm -rf "$work/loop" && mkdir -p "$work/loop"
  for i in $(seq "$n"); do "$reenact" -q --threads 1 pose --model lite "$work/clip.mp4" -o "$work/loop/j$i.npz"; done
}
batch() { rm -rf "$work/b" && "$reenact" -q --threads "$1" batch "$work/jobs.csv" -o "$work/b" --jobs "$1"; }
time_of() { local t0; t0=$(now); "$@"; awk -v a="$t0" -v b="$(now)" 'BEGIN { print b - a }'; }
declare -A result
for what in loop batch1 batch2; do
  for r in $(seq "$repeats"); do
    case $what in
      loop) time_of loop ;;
      batch1) time_of batch 1 ;;
      batch2) time_of batch 2 ;;
    esac
  done | median > "$work/$what.t"
  result[$what]=$(cat "$work/$what.t")
done
read -r load _ < /proc/loadavg
echo "load average at the end: $load"
echo
echo "| runner | $n jobs (s) | per job (s) | vs the shell loop, per job (s) |"
echo "|---|---|---|---|"
for what in loop batch1 batch2; do
  t=${result[$what]}
  awk -v w="$what" -v t="$t" -v n="$n" -v l="${result[loop]}" 'BEGIN {
    name = (w == "loop") ? "shell loop, one reenact per job" : (w == "batch1") ? "reenact batch --jobs 1" : "reenact batch --jobs 2 --threads 2"
    printf "| %s | %.2f | %.3f | %+.3f |\n", name, t, t / n, (t - l) / n }'
done
