#!/usr/bin/env bash
# The re-enacted person in the target's scene, over source x target pairs of ../shared/data
# (issue #36's table): travelling and in-place sources onto tight, wide and hand-held targets,
# 4 s of each, with the shipped appearance model and --check-pose.
#
#   scripts/transfer/placement_pairs.sh NEW_REENACT [OLD_REENACT] [OUT_DIR]
#
# NEW_REENACT runs with its defaults (--root scene) and with --root source (today's placement, for
# the feet and trunk numbers the old binary does not report); OLD_REENACT (a build from before
# --root existed, optional) with its defaults. Prints a markdown table; every run's JSON and video
# stay in OUT_DIR (default: a temporary folder).
set -euo pipefail
new=$1
old=${2:-}
out=${3:-$(mktemp -d /tmp/reenact-pairs.XXXXXX)}
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
data=${REENACT_TEST_DATA:-$root/../shared/data}/videos
model=$root/models/appearance/default.pt
mkdir -p "$out/clips"
export XDG_CACHE_HOME=$out/cache OMP_WAIT_POLICY=passive
clip() {  # name, input, ffmpeg filters/options
  [ -f "$out/clips/$1.mp4" ] || ffmpeg -v error -y -i "$2" -t 4 ${3:+-vf "$3"} -an -c:v libx264 -crf 18 "$out/clips/$1.mp4"
}
clip walk "$data/sports2d_demo4_walk_sideview.mp4" "scale=-2:720"
clip dance "$data/musepose_dance.mp4" ""
clip dumbbell "$data/sports2d_demo5_dumbbell_lateral_raise.mp4" ""
clip ubc_a "$data/ubc_fashion/91-3003CN5S.mp4" ""
clip ubc_b "$data/ubc_fashion/91BjuE6irxS.mp4" ""
clip aerobics "$data/romp_sample_video2_aerobics.mp4" "scale=-2:720"
# Hand-held: the dumbbell room seen through a window that drifts and shakes (up to 70 px).
clip handheld "$data/sports2d_demo5_dumbbell_lateral_raise.mp4" \
  "crop=iw-80:ih-60:40+40*sin(2*PI*t/3)+6*sin(2*PI*t*2.1):30+28*cos(2*PI*t/4)+5*sin(2*PI*t*1.7)"
cp "$root/demo/source_walk.mp4" "$out/clips/demo_walk.mp4"
cp "$root/demo/target_aerobics.mp4" "$out/clips/demo_aerobics.mp4"
pairs=(walk:ubc_a walk:ubc_b dance:ubc_a dance:aerobics walk:aerobics dumbbell:ubc_b demo_walk:demo_aerobics
       walk:handheld dance:handheld)
run() {  # tag, binary, pair, extra args
  local tag=$1 bin=$2 s=${3%%:*} t=${3##*:}
  shift 3
  local j="$out/$s-$t.$tag.json"
  [ -s "$j" ] && return 0
  echo "[pairs] $tag: $s -> $t" >&2
  "$bin" -q --threads 2 transfer "$out/clips/$s.mp4" "$out/clips/$t.mp4" --appearance-model "$model" --json \
    --check-pose -o "$out/$s-$t.$tag.mp4" "$@" > "$j.part" && mv "$j.part" "$j" || echo "[pairs] $tag $s -> $t failed" >&2
}
for p in "${pairs[@]}"; do
  run new "$new" "$p"
  run source "$new" "$p" --root source
  [ -n "$old" ] && run old "$old" "$p"
done
python3 - "$out" "${pairs[@]}" <<'PY'
import json, os, sys
out, pairs = sys.argv[1], sys.argv[2:]
def load(p, tag):
    f = os.path.join(out, p.replace(":", "-") + "." + tag + ".json")
    return json.load(open(f)) if os.path.exists(f) else None
print("| source → target | run | output / source duration | whole body in picture | person found | pose consistency (torso) | foot skate out / src (mm/frame) | float (mm) | trunk tilt out / src (°) | start frame | mean d_β (before placement) |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
for p in pairs:
    src = load(p, "source")
    for tag, name in (("old", "today (old binary)"), ("source", "--root source"), ("new", "new default (scene)")):
        j = load(p, tag)
        if not j:
            continue
        n = j["frames"]
        ratio = j["duration_s"] / j["source"]["duration_s"]
        inside = 1 - j["frames_leaving_picture"] / n
        pc = j.get("pose_consistency", {})
        pl = j.get("placement") or (src or {}).get("placement", {}) if tag == "old" else j.get("placement", {})
        feet = pl.get("feet", {}) if tag != "old" else {}
        skate = "%.1f / %.1f" % (feet["output"]["skate_mm_per_frame"], feet["source"]["skate_mm_per_frame"]) if feet else "–"
        flt = "%.0f" % feet["output"]["float_mm"] if feet else "–"
        tilt = pl.get("trunk_tilt_deg", {}) if tag != "old" else {}
        tilt_s = "%.1f / %.1f" % (tilt["output"], tilt["source"]) if tilt else "–"
        d = [w["d_beta"] for w in j["windows"] if w.get("d_beta") is not None]
        db = "%.2f" % (sum(d) / len(d)) if d else "–"
        g = [w["d_beta_generated"] for w in j["windows"] if w.get("d_beta_generated") is not None]
        if g and tag == "new":
            db += " (%.2f)" % (sum(g) / len(g))
        print(f"| {p.replace(':', ' → ')} | {name} | {ratio:.2f} | {100*inside:.0f} % | {100*pc.get('found_fraction', 0):.0f} % | "
              f"{pc.get('error_torso', float('nan')):.2f} | {skate} | {flt} | {tilt_s} | {j['start_frame']} | {db} |")
PY
echo "[pairs] runs in $out" >&2
