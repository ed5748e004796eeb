#!/usr/bin/env bash
# Fuzzes every parser target of tests/fuzz/ with libFuzzer (clang-16, ASan + UBSan) for
# FUZZ_SECONDS each (default 60), in build-fuzz/. Seed corpora are made at run time from
# ../shared/data (never copied into the repo) and the repo's own configs; each target has a
# dictionary in tests/fuzz/dict/. Corpora persist in build-fuzz/corpus/ across runs (fuzzing time
# adds up); crashes land in build-fuzz/findings/<target>/ and the script exits 1 when there is one
# (add it to tests/fuzz/regressions/<target>/ with its fix: tests/io/fuzz_regression_test.cpp
# replays them in the normal build).
#   scripts/fuzz/run.sh                    FUZZ_SECONDS=600 scripts/fuzz/run.sh bvh npz
set -uo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
build=${REENACT_FUZZ_BUILD:-$root/build-fuzz}
data=${REENACT_TEST_DATA:-$root/../shared/data}
seconds=${FUZZ_SECONDS:-60}
all=(bvh asf_amc deepmimic npy npz pickle dataset_yaml config_yaml tfjs_model batch_csv model_file)
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=("${all[@]}")
if ! command -v clang++-16 > /dev/null; then
  echo "fuzz: clang-16 is missing; install it with: scripts/setup.sh --deps --fuzz" >&2
  exit 2
fi
if [ ! -f "$build/build.ninja" ]; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-16 \
    -DREENACT_FUZZ=ON -DREENACT_BUILD_TESTS=OFF -DREENACT_BUILD_BENCH=OFF > "$build.cmake.log" 2>&1 ||
    { cat "$build.cmake.log" >&2; exit 2; }
fi
ninja -C "$build" $(printf 'fuzz_%s ' "${targets[@]}") > "$build/ninja.log" 2>&1 || { tail -30 "$build/ninja.log" >&2; exit 2; }
sep=$'\n#--reenact-fuzz-next-file--#\n'
seed() {  # seed TARGET NAME CONTENT-FILES...: one seed (two files joined with the separator), first 64 kB of each
  local dir=$build/corpus/$1 name=$2; shift 2
  mkdir -p "$dir"
  [ -f "$dir/seed_$name" ] && return 0
  { head -c 65536 "$1"; if [ $# -gt 1 ]; then printf '%s' "$sep"; head -c 65536 "$2"; fi; } > "$dir/seed_$name"
}
for f in "$data"/cmu_mocap/bvh_cgspeed/*.bvh "$data"/cmu_mocap/bvh_salsa_60_61/*.bvh "$data"/bandai_namco/*/*.bvh; do
  [ -f "$f" ] && seed bvh "$(basename "$f")" "$f"
done 2> /dev/null
for asf in "$data"/cmu_mocap/asf_amc/*/*.asf; do
  for amc in "$(dirname "$asf")"/*.amc; do [ -f "$amc" ] && seed asf_amc "$(basename "$amc")" "$asf" "$amc"; done
done
for m in "$data"/deepmimic_motions/humanoid3d_*.txt; do
  seed deepmimic "$(basename "$m")" "$m" "$data/deepmimic_motions/characters/humanoid3d.txt"
done
for f in "$root"/configs/motion/*.yaml; do seed dataset_yaml "$(basename "$f")" "$f"; done
# Batch job lists: the documented columns, quoting, comments, a bad row.
mkdir -p "$build/corpus/batch_csv"
printf 'id,command,source,target,output,options\nwalk,transfer,a.mp4,b.mp4,,"--crf 20 --side-by-side"\n# note\n"q""x",pose,,,,\n' > "$build/corpus/batch_csv/seed_transfer"
printf 'id,command,video,model,at,fps,seed\np1,pose,v.mp4,lite,,,\nr,appearance render,,,3,25,7\ns,sample,,,,,,\n' > "$build/corpus/batch_csv/seed_pose"
printf 'id,command,poses,appearance,model,output\nr1,appearance render,p.npz,v.mp4:10,m.pt,r1.mp4\n' > "$build/corpus/batch_csv/seed_render"
# Stage configs: the first byte picks the reader (0 pose, 1 behavior, 2 appearance).
mkdir -p "$build/corpus/config_yaml"
k=0
for stage in pose behavior appearance; do
  for f in "$root"/configs/$stage/*.yaml; do
    [ -f "$f" ] && { printf "\\x0$k"; cat "$f"; } > "$build/corpus/config_yaml/seed_${stage}_$(basename "$f")"
  done
  k=$((k + 1))
done
# TF.js models: the pinned package's small graphs, their manifest pointed at "weights.bin".
mkdir -p "$build/corpus/tfjs_model"
for m in antispoof liveness emotion; do
  j=$root/models/human-models/models/$m.json
  [ -f "$j" ] || continue
  /usr/bin/python3 - "$j" "${j%.json}.bin" "$build/corpus/tfjs_model/seed_$m" "$sep" << 'PY'
import json, sys
j = json.load(open(sys.argv[1]))
for g in j["weightsManifest"]:
    g["paths"] = ["weights.bin"]
open(sys.argv[3], "wb").write(json.dumps(j).encode() + sys.argv[4].encode() + open(sys.argv[2], "rb").read())
PY
done
# Model files: [kind] then edits [op][entry][length][payload] (tests/fuzz/fuzz_model_file.cpp): none,
# each op once on each kind, a YAML scalar rewrite and a weight edit.
mkdir -p "$build/corpus/model_file"
for kind in 0 1; do
  printf "\\x0$kind" > "$build/corpus/model_file/seed_${kind}_plain"
  for op in 0 1 2 3 4 5 6 7 8; do
    printf "\\x0$kind\\x0$op\\x02\\x08\\x05\\x01\\x07\\x03\\x41\\x42\\x43\\x44" > "$build/corpus/model_file/seed_${kind}_op$op"
  done
done
# npz / npy / pickle seeds: small archives written by reenact itself, and the shipped models' npz.
mkdir -p "$build/corpus/npz" "$build/corpus/npy" "$build/corpus/pickle"
for f in "$data"/cmu_mocap/expmap_8actions/*.npz "$root"/demo/*.npz; do
  [ -f "$f" ] && [ "$(stat -c %s "$f")" -lt 2000000 ] && cp -n "$f" "$build/corpus/npz/seed_$(basename "$f")"
done 2> /dev/null
/usr/bin/python3 - "$build/corpus" << 'PY'
import io, os, pickle, sys, zipfile
import numpy as np
out = sys.argv[1]
arrays = {"f4": np.arange(12, dtype="<f4").reshape(3, 4), "f8": np.linspace(0, 1, 5), "i8": np.arange(6, dtype="<i8"),
          "b1": np.array([True, False]), "u": np.array(["ab", "cde"]), "s": np.float64(2.5)}
for k, a in arrays.items():
    b = io.BytesIO(); np.save(b, a)
    open(os.path.join(out, "npy", "seed_" + k), "wb").write(b.getvalue())
b = io.BytesIO(); np.savez(b, positions=np.zeros((2, 17, 3), "<f4"), fps=np.float64(25)); open(os.path.join(out, "npz", "seed_small.npz"), "wb").write(b.getvalue())
tree = {"S1": {"Walking": np.zeros((3, 32, 3), "<f4"), "Eating 2": np.ones((2, 32, 3))}, "S5": {}}
for proto in (2, 4):
    open(os.path.join(out, "pickle", "seed_p%d" % proto), "wb").write(pickle.dumps(tree, protocol=proto))
PY
status=0
mkdir -p "$build/findings"
printf '| target | CPU seconds | CPU seconds in all (ledger) | runs | corpus | findings |\n|---|---|---|---|---|---|\n' > "$build/fuzz_summary.md"
for t in "${targets[@]}"; do
  mkdir -p "$build/corpus/$t" "$build/findings/$t"
  dict=$root/tests/fuzz/dict/$t.dict
  max_len=131072
  [ "$t" = tfjs_model ] && max_len=4000000  # a whole small graph with its weights
  args=(-max_total_time="$seconds" -max_len=$max_len -timeout=20 -rss_limit_mb=2048 -print_final_stats=1
        -artifact_prefix="$build/findings/$t/")
  [ -f "$dict" ] && args+=(-dict="$dict")
  echo "fuzz: $t for $seconds s"
  started=$(date +%s)
  # The fuzzer's CPU time (user + sys), not the wall time: beside other work it gets less than its core.
  TIMEFORMAT='%3U %3S'
  cpu=$( { time (cd "$build" && "./tests/fuzz/fuzz_$t" "${args[@]}" "$build/corpus/$t" > "$build/findings/$t.log" 2>&1); } 2>&1 )
  rc=$?
  wall=$(( $(date +%s) - started ))  # a finding ends the run early: the ledger keeps the time it ran
  took=$(echo "$cpu" | awk '{ printf "%d", $1 + $2 + 0.5 }')
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$build/findings/$t.log" | grep -o '[0-9]*$')
  n=$(ls "$build/findings/$t" | wc -l)
  # The ledger adds up the CPU time each target was fuzzed on this machine (its corpus goes on from
  # there): time stamp, target, CPU seconds, inputs run, wall seconds.
  printf '%s\t%s\t%s\t%s\t%s\n' "$(date -u +%FT%TZ)" "$t" "$took" "${runs:-0}" "$wall" >> "$build/fuzz_ledger.tsv"
  total=$(awk -F'\t' -v t="$t" '$2 == t { s += $3 } END { print s + 0 }' "$build/fuzz_ledger.tsv")
  printf '| %s | %s | %s | %s | %s | %s |\n' "$t" "$took" "$total" "${runs:-?}" "$(ls "$build/corpus/$t" | wc -l)" "$n" >> "$build/fuzz_summary.md"
  if [ $rc -ne 0 ] || [ "$n" -gt 0 ]; then
    status=1
    echo "fuzz: $t found something (exit $rc): $build/findings/$t/ ; log $build/findings/$t.log" >&2
    grep -m3 -E 'ERROR|SUMMARY|terminate|what\(\)' "$build/findings/$t.log" >&2
  fi
done
cat "$build/fuzz_summary.md"
exit $status
