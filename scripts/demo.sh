#!/usr/bin/env bash
# `make demo`: set-up when needed (scripts/setup.sh), then the shipped demo pair through
# `reenact transfer` with the shipped models — the woman of demo/target_aerobics.mp4 performs the
# walk of demo/source_walk.mp4 from her own starting posture, in her own studio. Writes
#   demo-out/transfer.mp4      the result, at the target's size and frame rate
#   demo-out/side_by_side.mp4  source | target | result, labelled
#   demo-out/debug/index.html  the frame-by-frame viewer (open it in a browser)
# and prints their paths. A second run takes the pose tracks from the cache.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
scripts/setup.sh  # idempotent: seconds when everything is there, else installs and builds
out=${REENACT_DEMO_OUT:-demo-out}
case $out in /*) shown=$out ;; *) shown=$root/$out ;; esac
mkdir -p "$out"
start=$(date +%s)
reenact=(build/pipeline/reenact)
common=(demo/source_walk.mp4 demo/target_aerobics.mp4 --appearance-model models/appearance/default.pt)
"${reenact[@]}" transfer "${common[@]}" -o "$out/transfer.mp4" --debug "$out/debug" --json > "$out/transfer.json"
"${reenact[@]}" transfer "${common[@]}" -o "$out/side_by_side.mp4" --side-by-side
echo
echo "demo done in $(( $(date +%s) - start )) s:"
echo "  result:        $shown/transfer.mp4"
echo "  side by side:  $shown/side_by_side.mp4"
echo "  debug viewer:  $shown/debug/index.html"
echo "  summary:       $shown/transfer.json"
