#!/usr/bin/env bash
# Runs every benchmark in bench/ and prints their tables. Pass-through: REPEATS (default 5).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${REENACT_BUILD_DIR:-$root/build}
echo "## Video decode + re-encode (1280x720) vs ffmpeg CLI"
"$build/bench/transcode_bench" --repeats "${REPEATS:-5}"
echo
echo "## Motion-capture parse + forward kinematics"
"$build/bench/motion_parse_bench" --repeats "${REPEATS:-20}"
echo
echo "## Pose graph models: reenact (ATen) vs TF.js WASM, per call"
# TF.js 4.22 (pinned in scripts/tfjs/package-lock.json) runs the same graphs for comparison.
[ -d "$root/scripts/tfjs/node_modules/@tensorflow" ] || (cd "$root/scripts/tfjs" && npm ci --silent --no-audit --no-fund)
"$build/bench/pose_model_bench" --repeats "${REPEATS:-30}"
echo
echo "## Behavior model: training iteration (paper.yaml) and transfer, reenact vs PyTorch"
# /usr/bin/python3 with python3-torch runs the same model (scripts/bench/behavior_step.py).
"$build/bench/behavior_bench" --repeats "${REPEATS:-10}"
echo
echo "## Appearance renderer (VUNet): training step and rendering, reenact vs PyTorch"
# /usr/bin/python3 with python3-torch runs the same network (scripts/bench/appearance_step.py).
"$build/bench/appearance_bench" --repeats "${REPEATS:-5}"
echo
echo "## reenact batch: overhead per job vs a shell loop"
"$root/bench/batch_bench.sh" 8
