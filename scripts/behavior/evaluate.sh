#!/bin/sh
# The evaluation protocol of the behavior model (issue 5): trains cAE, cVAE, the model without
# disentanglement (gamma_C = 0) and the full model, all at I_KL = 100 nats, on the training split of
# configs/motion/cmu_bandai.yaml, trains flows for the variational ones, scores every model on the
# held-out split and prints the combined tables. About 1.5-2 h on 2 idle cores; models, logs and
# JSON go to OUT (default eval-behavior/). Killed runs continue where they stopped when re-run.
#   scripts/behavior/evaluate.sh [OUT]
set -eu
cd "$(dirname "$0")/../.."
R=build/pipeline/reenact
OUT=${1:-eval-behavior}
mkdir -p "$OUT"
[ -f "$OUT/cmu_bandai.npz" ] || $R dataset build --config configs/motion/cmu_bandai.yaml -o "$OUT/cmu_bandai.npz"
for v in cae cvae no_posture full; do
  if [ ! -f "$OUT/$v.pt" ]; then
    RESUME=""; [ -f "$OUT/$v.pt.ckpt" ] && RESUME=--resume
    $R train behavior --config configs/behavior/eval/$v.yaml --data "$OUT/cmu_bandai.npz" -o "$OUT/$v.pt" $RESUME
  fi
  if [ "$v" != cae ] && { [ ! -f "$OUT/$v.flow.csv" ] || [ -f "$OUT/$v.pt.flow.ckpt" ]; }; then
    RESUME=""; [ -f "$OUT/$v.pt.flow.ckpt" ] && RESUME=--resume
    $R train flow --model "$OUT/$v.pt" --data "$OUT/cmu_bandai.npz" --epochs 60 $RESUME
  fi
  [ -s "$OUT/$v.json" ] || $R eval behavior --model "$OUT/$v.pt" --data "$OUT/cmu_bandai.npz" --json > "$OUT/$v.json"
done
/usr/bin/python3 scripts/behavior/eval_table.py cAE="$OUT/cae.json" cVAE="$OUT/cvae.json" \
  "gamma_C=0"="$OUT/no_posture.json" full="$OUT/full.json"
