#!/usr/bin/python3
"""Markdown tables from `reenact eval appearance --json` files (scripts/appearance/evaluate.sh).

One table per file (named <person>.<run>.json): every method's row, the model's first; then the
pose error per pair of keypoints (missed share in brackets) where the file has it.
  scripts/appearance/eval_table.py eval-appearance/*.json
"""
import json
import math
import os
import sys

COLUMNS = [("psnr", "PSNR dB", "{:.2f}"), ("ssim", "SSIM", "{:.3f}"), ("l1_masked", "masked L1", "{:.4f}"),
           ("l1", "L1", "{:.4f}"), ("pose_error", "pose error (torso)", "{:.3f}"),
           ("pose_missed", "missed kp", "{:.1%}"), ("pose_error_vs_real", "vs MoveNet on real", "{:.3f}"),
           ("flicker", "flicker", "{:.2f}")]


def cell(value, fmt):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return fmt.format(value)


def main(paths):
    for path in paths:
        with open(path) as f:
            data = json.load(f)
        print(f"\n{os.path.basename(path)[:-5]}\n")
        print("| method | frames | " + " | ".join(c[1] for c in COLUMNS) + " |")
        print("|---|---|" + "---|" * len(COLUMNS))
        for row in data["rows"]:
            cells = [cell(row.get(k), fmt) for k, _, fmt in COLUMNS]
            print(f"| {row['method']} | {row['frames']} | " + " | ".join(cells) + " |")
        parts = [r for r in data["rows"] if r.get("pose_by_part")]
        if parts:
            # Pose error (torso lengths) and missed keypoints per pair of keypoints: where renders lose the pose.
            names = list(parts[0]["pose_by_part"])
            print("\n| method | " + " | ".join(names) + " |\n|---|" + "---|" * len(names))
            for r in parts:
                cells = [f"{cell(r['pose_by_part'][n].get('error'), '{:.3f}')} ({cell(r['pose_by_part'][n].get('missed'), '{:.0%}')})"
                         for n in names]
                print(f"| {r['method']} | " + " | ".join(cells) + " |")
        if data.get("swaps"):
            # Identity swaps: look of one person, poses of another (look match: renders wearing the look's colours).
            print("\n| look of | poses of | frames | pose error (torso) | missed kp | look match |\n|---|---|---|---|---|---|")
            for r in data["swaps"]:
                print(f"| {r['appearance']} | {r['pose']} | {r['frames']} | {cell(r.get('pose_error'), '{:.3f}')} | "
                      f"{cell(r.get('pose_missed'), '{:.1%}')} | {cell(r.get('look_match'), '{:.0%}')} |")


if __name__ == "__main__":
    main(sys.argv[1:])
