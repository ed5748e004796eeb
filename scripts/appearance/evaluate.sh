#!/bin/sh
# The evaluation protocol of the appearance renderer (issue 9). Per target person (default: the
# aerobics and the side-view walk clips), on 2 cores, each training with a 60-minute budget:
#   scratch   configs/appearance/cpu.yaml from random weights
#   unet      configs/appearance/unet.yaml (no appearance branch; the baseline)
#   l1_only   configs/appearance/l1_only.yaml (the perceptual-term ablation)
#   finetune  cpu.yaml from the generic model (--init)
# The generic model is trained on every other shared video (not the targets) for GENERIC_STEPS
# steps, in sittings of SITTING_MIN minutes (resumed across sessions). Then every model is scored on
# its person's held-out frames with the nearest-neighbour baseline, and the tables are printed.
# A killed run continues when the script is run again, with the rest of its budget.
#   scripts/appearance/evaluate.sh [OUT]        (OUT default: eval-appearance/)
set -eu
cd "$(dirname "$0")/../.."
R="build/pipeline/reenact --threads 2"
OUT=${1:-eval-appearance}
V=../shared/data/videos
TARGETS=${TARGETS:-"aerobics:$V/romp_sample_video2_aerobics.mp4 walk:$V/sports2d_demo4_walk_sideview.mp4"}
OTHERS=${OTHERS:-"$V/sports2d_demo5_dumbbell_lateral_raise.mp4 $V/ubc_fashion $V/musepose_dance.mp4 $V/openpose_video.avi"}
BUDGET_MIN=${BUDGET_MIN:-60}
GENERIC_STEPS=${GENERIC_STEPS:-6000}
SITTING_MIN=${SITTING_MIN:-60}
export OMP_WAIT_POLICY=passive
mkdir -p "$OUT"

# Minutes left of a run's budget: the budget minus the seconds its CSV log has recorded.
left() {
  [ -f "$2" ] || { echo "$1"; return; }
  tail -n 1 "$2" | awk -F, -v b="$1" '{ if ($NF ~ /^[0-9.]+$/) { l = b - $NF / 60; print (l > 0 ? l : 0) } else print b }'
}

# train NAME DATA ARGS...: one budgeted run, resumed if a checkpoint is there; skipped when done.
train() {
  name=$1 data=$2; shift 2
  [ -f "$OUT/$name.pt" ] && [ ! -f "$OUT/$name.pt.ckpt" ] && [ -f "$OUT/$name.done" ] && return 0
  resume=""; [ -f "$OUT/$name.pt.ckpt" ] && resume=--resume
  minutes=$(left "$BUDGET_MIN" "$OUT/$name.csv")
  if awk -v m="$minutes" 'BEGIN { exit !(m > 0.5) }'; then
    $R train appearance --data "$data" -o "$OUT/$name.pt" --minutes "$minutes" $resume "$@"
  fi
  touch "$OUT/$name.done"
}

for t in $TARGETS; do
  name=${t%%:*} video=${t#*:}
  [ -f "$OUT/$name.npz" ] || $R appearance dataset "$video" --size 128 -o "$OUT/$name.npz"
done
[ -f "$OUT/generic.npz" ] || $R appearance dataset $OTHERS --size 128 -o "$OUT/generic.npz"
# The generic model: GENERIC_STEPS steps, SITTING_MIN minutes per run of this script.
if [ ! -f "$OUT/generic.pt" ] || [ -f "$OUT/generic.pt.ckpt" ]; then
  resume=""; [ -f "$OUT/generic.pt.ckpt" ] && resume=--resume
  $R train appearance --data "$OUT/generic.npz" --config configs/appearance/cpu.yaml --steps "$GENERIC_STEPS" \
    -o "$OUT/generic.pt" --minutes "$SITTING_MIN" $resume
fi
generic_done=1; [ -f "$OUT/generic.pt.ckpt" ] && generic_done=0

for t in $TARGETS; do
  name=${t%%:*}
  train "$name.scratch" "$OUT/$name.npz" --config configs/appearance/cpu.yaml
  train "$name.unet" "$OUT/$name.npz" --config configs/appearance/unet.yaml
  train "$name.l1_only" "$OUT/$name.npz" --config configs/appearance/l1_only.yaml
  [ $generic_done = 1 ] && train "$name.finetune" "$OUT/$name.npz" --init "$OUT/generic.pt" --config configs/appearance/cpu.yaml
  for m in scratch l1_only finetune; do
    [ -f "$OUT/$name.$m.pt" ] && [ ! -f "$OUT/$name.$m.pt.ckpt" ] || continue
    [ -s "$OUT/$name.$m.json" ] || $R eval appearance --model "$OUT/$name.$m.pt" --data "$OUT/$name.npz" \
      --baseline-unet "$OUT/$name.unet.pt" --json > "$OUT/$name.$m.json"
  done
done
/usr/bin/python3 scripts/appearance/eval_table.py "$OUT"/*.json
