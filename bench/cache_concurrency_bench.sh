#!/usr/bin/env bash
# Many processes, one cache (issue #35): N `reenact transfer` runs started together onto one
# target with one fresh cache, and `reenact batch --jobs 2` with 4 rows onto one target, each
# fitting the shipped appearance model for FIT minutes. Prints a markdown table: processes, fits
# run (logs that say "fitting the appearance model"), failures, wall time.
#   bench/cache_concurrency_bench.sh [REENACT] [N] [FIT]     (defaults: build/pipeline/reenact, 4, 0.5)
# Run it with an older binary for the before column (any build of reenact takes the same options).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
reenact=$(readlink -f "${1:-$root/build/pipeline/reenact}")
n=${2:-4} fit=${3:-0.5}
src=$root/demo/source_walk.mp4 tgt=$root/demo/target_aerobics.mp4
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
now() { date +%s.%N; }

echo "| scenario | processes | fits run | failures | wall time (s) |"
echo "|---|---|---|---|---|"
mkdir -p "$work/a"
t0=$(now)
for k in $(seq "$n"); do
  (rc=0; XDG_CACHE_HOME=$work/a/cache "$reenact" --threads 1 transfer "$src" "$tgt" --fit-appearance "$fit" \
     -o "$work/a/out$k.mp4" > /dev/null 2> "$work/a/log$k" || rc=$?; echo $rc > "$work/a/rc$k") &
done
wait
t1=$(now)
fits=$({ grep -l "fitting the appearance model" "$work"/a/log* || true; } | wc -l)
fails=$({ grep -vx 0 "$work"/a/rc* || true; } | wc -l)
echo "| $n transfers started together onto one target | $n | $fits | $fails | $(awk "BEGIN { printf \"%.1f\", $t1 - $t0 }") |"
for k in $(seq "$n"); do
  [ "$(cat "$work/a/rc$k")" = 0 ] || sed -n '$p' "$work/a/log$k" | sed "s/^/  failure $k: /" >&2
done

mkdir -p "$work/b"
{
  echo "id,command,source,target,fit_appearance"
  for k in 1 2 3 4; do echo "job$k,transfer,$src,$tgt,$fit"; done
} > "$work/b/jobs.csv"
t0=$(now)
rc=0
XDG_CACHE_HOME=$work/b/cache "$reenact" -q --threads 2 batch "$work/b/jobs.csv" -o "$work/b/out" --jobs 2 || rc=$?
t1=$(now)
fits=$({ grep -l "fitting the appearance model" "$work"/b/out/logs/*.log || true; } | wc -l)
fails=$(grep -c '"state":"failed"' "$work/b/out/status.jsonl" || true)
echo "| batch, 4 rows onto one target, --jobs 2 (exit $rc) | 4 (2 at a time) | $fits | $fails | $(awk "BEGIN { printf \"%.1f\", $t1 - $t0 }") |"
