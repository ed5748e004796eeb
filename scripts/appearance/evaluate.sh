#!/bin/sh
# The evaluation protocol of the appearance renderer (issue 9). Per target person (default: the
# aerobics and the side-view walk clips), on 2 cores, each training with a 60-minute budget:
#   scratch   configs/appearance/cpu.yaml from random weights
#   unet      configs/appearance/unet.yaml (no appearance branch; the baseline)
#   l1_only   configs/appearance/l1_only.yaml (the perceptual-term ablation)
#   finetune  cpu.yaml from the generic model (--init)
# (CONFIG replaces cpu.yaml in scratch and finetune, e.g. configs/appearance/warp.yaml.)
# The generic model is trained on every other shared video (not the targets) with GENERIC_CONFIG
# (default configs/appearance/cpu.yaml; hue_stretch.yaml is the augmentation tried against failed
# identity swaps, README) for GENERIC_STEPS steps, in sittings of SITTING_MIN minutes (resumed
# across sessions). Then every model is scored on
# its person's held-out frames with the nearest-neighbour baseline, and the tables are printed.
# A killed run continues when the script is run again, with the rest of its budget. Finally the
# identity swaps: the generic model with each UBC-Fashion model's appearance in the other's poses.
#   scripts/appearance/evaluate.sh [OUT]        (OUT default: eval-appearance/)
# Environment: RUNS (default "scratch unet l1_only finetune"), CONFIG, THREADS (2), BUDGET_MIN (60), FINETUNE_MIN
# (= BUDGET_MIN), GENERIC_STEPS, SITTING_MIN, STEPS_PER_MIN (22: cpu.yaml's 2.6 s per step; a run's
# step count is its budget times this, so that its learning-rate decay completes).
# Everything stays in OUT; copy the *.json, *.csv and grids elsewhere to keep them (the models of
# the NC-licensed clips are not for shipping).
set -eu
cd "$(dirname "$0")/../.."
R="${REENACT:-build/pipeline/reenact} --threads ${THREADS:-2}"  # REENACT: another binary (a copy keeps a rebuild from clashing)
OUT=${1:-eval-appearance}
V=../shared/data/videos
# NAME:VIDEO[:HELD_OUT]: the walker leaves the picture in the last second, so a quarter is held out.
TARGETS=${TARGETS:-"aerobics:$V/romp_sample_video2_aerobics.mp4 walk:$V/sports2d_demo4_walk_sideview.mp4:0.25"}
OTHERS=${OTHERS:-"$V/sports2d_demo5_dumbbell_lateral_raise.mp4 $V/ubc_fashion $V/musepose_dance.mp4 $V/openpose_video.avi"}
BUDGET_MIN=${BUDGET_MIN:-60}
FINETUNE_MIN=${FINETUNE_MIN:-$BUDGET_MIN}
GENERIC_STEPS=${GENERIC_STEPS:-6000}
GENERIC_CONFIG=${GENERIC_CONFIG:-configs/appearance/cpu.yaml}
CONFIG=${CONFIG:-configs/appearance/cpu.yaml}
SITTING_MIN=${SITTING_MIN:-60}
STEPS_PER_MIN=${STEPS_PER_MIN:-22}
RUNS=${RUNS:-"scratch unet l1_only finetune"}
UBC=${UBC:-$V/ubc_fashion}
export OMP_WAIT_POLICY=passive
mkdir -p "$OUT"

# Minutes left of a run's budget: the budget minus the seconds its CSV log has recorded.
left() {
  [ -f "$2" ] || { echo "$1"; return; }
  tail -n 1 "$2" | awk -F, -v b="$1" '{ if ($NF ~ /^[0-9.]+$/) { l = b - $NF / 60; print (l > 0 ? l : 0) } else print b }'
}

wanted() { case " $RUNS " in *" $1 "*) return 0 ;; esac; return 1; }

# train NAME DATA BUDGET ARGS...: one budgeted run (BUDGET * STEPS_PER_MIN steps), resumed if a
# checkpoint is there; skipped when done.
train() {
  # Its own names: the caller's loop uses $name.
  local run="$1" data="$2" budget="$3" resume minutes
  shift 3
  [ -f "$OUT/$run.pt" ] && [ ! -f "$OUT/$run.pt.ckpt" ] && [ -f "$OUT/$run.done" ] && return 0
  resume=""; [ -f "$OUT/$run.pt.ckpt" ] && resume=--resume
  minutes=$(left "$budget" "$OUT/$run.csv")
  if awk -v m="$minutes" 'BEGIN { exit !(m > 0.5) }'; then
    $R train appearance --data "$data" -o "$OUT/$run.pt" --minutes "$minutes" \
      --steps "$(awk -v b="$budget" -v r="$STEPS_PER_MIN" 'BEGIN { print int(b * r) }')" $resume "$@"
  fi
  touch "$OUT/$run.done"
}

for t in $TARGETS; do
  name=${t%%:*} rest=${t#*:}
  video=${rest%%:*} held=""
  [ "$video" != "$rest" ] && held="--held-out ${rest#*:}"
  [ -f "$OUT/$name.npz" ] || $R appearance dataset "$video" --size 128 $held -o "$OUT/$name.npz"
done
[ -f "$OUT/generic.npz" ] || $R appearance dataset $OTHERS --size 128 -o "$OUT/generic.npz"
# The generic model: GENERIC_STEPS steps, SITTING_MIN minutes per run of this script.
# FINETUNE_FROM_PARTIAL=1: fine-tune from generic.pt as it stands after its last sitting (its
# checkpoint stays, so a later run without it continues the pre-training).
partial=${FINETUNE_FROM_PARTIAL:-0}
if wanted finetune && [ "$partial" != 1 ] && { [ ! -f "$OUT/generic.pt" ] || [ -f "$OUT/generic.pt.ckpt" ]; }; then
  resume=""; [ -f "$OUT/generic.pt.ckpt" ] && resume=--resume
  $R train appearance --data "$OUT/generic.npz" --config "$GENERIC_CONFIG" --steps "$GENERIC_STEPS" \
    -o "$OUT/generic.pt" --minutes "$SITTING_MIN" $resume
fi
generic_done=1; [ -f "$OUT/generic.pt.ckpt" ] && [ "$partial" != 1 ] && generic_done=0
[ -f "$OUT/generic.pt" ] || generic_done=0

for t in $TARGETS; do
  name=${t%%:*}
  wanted scratch && train "$name.scratch" "$OUT/$name.npz" "$BUDGET_MIN" --config "$CONFIG"
  wanted unet && train "$name.unet" "$OUT/$name.npz" "$BUDGET_MIN" --config configs/appearance/unet.yaml
  wanted l1_only && train "$name.l1_only" "$OUT/$name.npz" "$BUDGET_MIN" --config configs/appearance/l1_only.yaml
  wanted finetune && [ $generic_done = 1 ] && train "$name.finetune" "$OUT/$name.npz" "$FINETUNE_MIN" \
    --init "$OUT/generic.pt" --config "$CONFIG"
  for m in scratch l1_only finetune; do
    # .done: the run used its budget (a run ended by it keeps its checkpoint, for a longer --resume).
    [ -f "$OUT/$name.$m.pt" ] && [ -f "$OUT/$name.$m.done" ] || continue
    unet=""; [ -f "$OUT/$name.unet.pt" ] && [ -f "$OUT/$name.unet.done" ] && unet="--baseline-unet $OUT/$name.unet.pt"
    [ -s "$OUT/$name.$m.json" ] || $R eval appearance --model "$OUT/$name.$m.pt" --data "$OUT/$name.npz" \
      $unet --json > "$OUT/$name.$m.json"
  done
done
# Identity swaps between the two UBC-Fashion people, with the generic model (it saw both).
if [ $generic_done = 1 ] && [ -f "$OUT/generic.pt" ]; then
  [ -f "$OUT/ubc.npz" ] || $R appearance dataset "$UBC" --size 128 -o "$OUT/ubc.npz"
  [ -s "$OUT/ubc.swaps.json" ] || $R eval appearance --model "$OUT/generic.pt" --data "$OUT/ubc.npz" --swaps \
    --swap-grid "$OUT/ubc.swaps.png" --json > "$OUT/ubc.swaps.json"
fi
ls "$OUT"/*.json >/dev/null 2>&1 && /usr/bin/python3 scripts/appearance/eval_table.py "$OUT"/*.json
