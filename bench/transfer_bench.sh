#!/usr/bin/env bash
# End-to-end `reenact transfer` on a 10 s 1280x720 source (the dumbbell clip) and a 10 s 1280x720
# target (the side-view walk), on the machine's cores (REENACT_THREADS, default all), printing a
# table: seconds per stage, as a multiple of the video's duration, and peak RSS (GNU time).
#   1. fit      no appearance model given: the shipped model fine-tuned on the target with
#               --fit-appearance $FIT (default auto, the command's default; or minutes), pose tracks cold
#   2. cold     pose tracks recomputed, the appearance model from the cache (what a user's
#               second target video costs once its model exists; "with a cached appearance model")
#   3. warm     everything cached but rendering and encoding
#   bench/transfer_bench.sh [WORKDIR]      (default: bench-transfer/, kept for inspection)
#   FIT=10 FIT_CONFIG=configs/appearance/fit_whole.yaml: the fit before #33 (whole network, 240 steps)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${REENACT_BUILD_DIR:-$root/build}
work=${1:-$root/bench-transfer}
fit=${FIT:-${FIT_MIN:-auto}}  # FIT_MIN: the old name
fit_args=(--fit-appearance "$fit")
[ -n "${FIT_CONFIG:-}" ] && fit_args+=(--fit-config "$FIT_CONFIG")
threads=${REENACT_THREADS:-0}
V=$root/../shared/data/videos
mkdir -p "$work"
export XDG_CACHE_HOME=$work/cache OMP_WAIT_POLICY=passive
src=$work/source_720p.mp4 tgt=$work/target_720p.mp4
[ -f "$src" ] || ffmpeg -v error -y -i "$V/sports2d_demo5_dumbbell_lateral_raise.mp4" -t 10 -c:v libx264 -crf 18 -c:a copy "$src"
[ -f "$tgt" ] || ffmpeg -v error -y -i "$V/sports2d_demo4_walk_sideview.mp4" -t 10 -c:v libx264 -crf 18 -c:a copy "$tgt"

run() {  # NAME ARGS...: one timed transfer; its JSON summary and GNU time's report kept
  local name=$1; shift
  /usr/bin/time -v -o "$work/$name.time" "$build/pipeline/reenact" -q --threads "$threads" transfer "$src" "$tgt" \
    -o "$work/$name.mp4" --json "$@" > "$work/$name.json"
}
# REUSE_FIT=1: keep an earlier fit run (its cached model and numbers) and time only cold and warm.
if [ "${REUSE_FIT:-0}" != 1 ] || [ ! -s "$work/fit.json" ]; then
  rm -rf "$work/cache"
  run fit "${fit_args[@]}"
fi
rm -rf "$work/cache/reenact/tracks"
run cold "${fit_args[@]}"  # the same fit settings: the cached model's key
run warm "${fit_args[@]}"

/usr/bin/python3 - "$work" <<'PY'
import json, re, sys
work = sys.argv[1]
rows = []
for name in ("fit", "cold", "warm"):
    j = json.load(open(f"{work}/{name}.json"))
    t = open(f"{work}/{name}.time").read()
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", t).group(1)) / 1024 ** 2
    rows.append((name, j, rss))
stages = ["source_pose", "target_pose", "behavior", "appearance", "render_encode", "total"]
details = ["render_network", "composite", "encode"]
dur = rows[0][1]["duration_s"]
print(f"output: {rows[0][1]['frames']} frames, {rows[0][1]['width']}x{rows[0][1]['height']}, {dur:.2f} s; "
      f"appearance fit: {rows[0][1]['appearance'].get('steps')} steps, held-out L1 "
      f"{rows[0][1]['appearance'].get('held_out_l1', float('nan')):.4f}, "
      f"{'stopped early' if rows[0][1]['appearance'].get('stopped_early') else 'to its budget'}")
print("| run | " + " | ".join(stages) + " | x real time | peak RSS | render: network / composite / encode |")
print("|---" * (len(stages) + 4) + "|")
for name, j, rss in rows:
    s = j["seconds"]
    d = s.get("detail", {})
    print(f"| {name} | " + " | ".join(f"{s.get(k, 0):.1f}" for k in stages) +
          f" | {s['total'] / dur:.2f}x | {rss:.2f} GB | " + " / ".join(f"{d.get(k, float('nan')):.1f}" for k in details) + " |")
PY
