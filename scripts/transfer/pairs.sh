#!/usr/bin/env bash
# Transfers between pairs of shared videos with their pose-consistency numbers (issue 10's
# "rendered transfers" evidence): each pair through `reenact transfer --check-pose --json`, a
# side-by-side video and a strip of every 20th frame (PNG), then a table.
#   scripts/transfer/pairs.sh [OUT]           (OUT default: eval-transfer/)
# PAIRS: "name:SOURCE:TARGET:APPEARANCE_ARGS" separated by spaces (APPEARANCE_ARGS with commas for
# spaces); the default uses the shipped appearance model on the aerobics target (its person).
set -euo pipefail
cd "$(dirname "$0")/../.."
V=../shared/data/videos
OUT=${1:-eval-transfer}
C=../shared/data/cmu_mocap
M=models/appearance/default.pt
PAIRS=${PAIRS:-"walk_to_aerobics:$V/sports2d_demo4_walk_sideview.mp4:$V/romp_sample_video2_aerobics.mp4:--appearance-model,$M
dance_to_aerobics:$V/musepose_dance.mp4:$V/romp_sample_video2_aerobics.mp4:--appearance-model,$M
streetdance_to_aerobics:$V/openpose_video.avi:$V/romp_sample_video2_aerobics.mp4:--appearance-model,$M
cmu_walk_to_aerobics:$C/asf_amc/02/02_02.amc:$V/romp_sample_video2_aerobics.mp4:--appearance-model,$M
cmu_salsa_to_aerobics:$C/bvh_salsa_60_61/60_01_scaled.bvh:$V/romp_sample_video2_aerobics.mp4:--appearance-model,$M,--capture-fps,60,--source-range,0:10"}
export OMP_WAIT_POLICY=passive
mkdir -p "$OUT"
for p in $PAIRS; do
  IFS=: read -r name src tgt app <<< "$p"
  [ -s "$OUT/$name.json" ] && continue
  # shellcheck disable=SC2086
  build/pipeline/reenact -q transfer "$src" "$tgt" ${app//,/ } --check-pose --json -o "$OUT/$name.mp4" > "$OUT/$name.json.part"
  mv "$OUT/$name.json.part" "$OUT/$name.json"
  # shellcheck disable=SC2086
  build/pipeline/reenact -q transfer "$src" "$tgt" ${app//,/ } --side-by-side -o "$OUT/$name.sbs.mp4"
  ffmpeg -v error -y -i "$OUT/$name.sbs.mp4" -vf "select='not(mod(n\,20))',scale=-2:120,tile=1x8" -frames:v 1 "$OUT/$name.strip.png"
done
/usr/bin/python3 - "$OUT" <<'PY'
import glob, json, sys
print("| pair | frames | pose error (torso) | frozen baseline | person found | leaving picture | d_beta (mean) | x real time |")
print("|---|---|---|---|---|---|---|---|")
for f in sorted(glob.glob(sys.argv[1] + "/*.json")):
    if f.endswith(".part"): continue
    j = json.load(open(f)); c = j["pose_consistency"]
    d = [w["d_beta"] for w in j["windows"] if w["d_beta"] is not None]
    print(f"| {f.split('/')[-1][:-5]} | {j['frames']} | {c['error_torso']:.3f} | {c['frozen_baseline_torso']:.3f} | "
          f"{100 * c['found_fraction']:.0f} % | {j['frames_leaving_picture']} | {sum(d) / max(len(d), 1):.2f} | "
          f"{j['realtime_factor']:.1f}x |")
PY
