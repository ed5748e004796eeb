#!/usr/bin/env bash
# A real Slurm on this machine (Debian's slurm-wlm and munge, installed by scripts/setup.sh): a one-node
# cluster (munged, slurmctld, slurmd; localhost only, state in a temp folder), submits
# scripts/slurm/batch.sbatch as a 4-task array over a small job list on the demo clips, waits,
# prints squeue while it runs and the job-completion records, then runs the same list unsharded
# with `reenact batch` and checks that every output equals the array's (pose tracks array by
# array, renders frame by frame); then 4 array tasks of transfers onto one target sharing one
# cache: exactly one fits the appearance model, the others wait and reuse it, the 4 videos are the
# same. Stops the cluster on exit. Needs root (or sudo) for apt.
#
#   scripts/slurm/test_local_cluster.sh [BUILD_DIR]      (default: build)
#
# Accounting (sacct) needs slurmdbd and a database; this cluster records finished jobs with
# jobcomp/filetxt instead, printed at the end.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=$(cd "${1:-$root/build}" && pwd)
reenact=$build/pipeline/reenact
[ -x "$reenact" ] || { echo "no $reenact: build first (make test or scripts/setup.sh)" >&2; exit 2; }
say() { printf '[slurm-test] %s\n' "$*" >&2; }
as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

# A test installs nothing: scripts/setup.sh (which `make test` runs first) installs both.
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  say "slurm-wlm and munge are not installed: run scripts/setup.sh (or apt-get install slurm-wlm munge)"; exit 1
fi

work=$(mktemp -d /tmp/reenact-slurm.XXXXXX)
export XDG_CACHE_HOME=$work/cache-first   # the jobs below cache into the test's folder, not ~/.cache
host=$(hostname -s)
export SLURM_CONF=$work/slurm.conf
cleanup() {
  for p in slurmd slurmctld munged; do
    [ -f "$work/$p.pid" ] && as_root kill "$(cat "$work/$p.pid")" 2>/dev/null || true
  done
  sleep 1
  rm -rf "$work"
}
trap cleanup EXIT

# --- munge: its own key and socket in the temp folder ---------------------------------------------
mkdir -p "$work/munge" "$work/state" "$work/spool" "$work/out"
as_root dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
as_root chmod 400 "$work/munge/munge.key"
as_root chmod 700 "$work/munge"
as_root munged --force --key-file="$work/munge/munge.key" --socket="$work/munge/socket" \
  --pid-file="$work/munged.pid" --log-file="$work/munge/munged.log" --seed-file="$work/munge/seed"

# --- slurm.conf: one node, this machine's cores and memory ---------------------------------------
# Two free ports (a cluster left over by a killed run must not take this one's).
read -r ctld_port slurmd_port < <(/usr/bin/python3 -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*(x.getsockname()[1] for x in s))')
cpus=$(nproc)
mem_mb=$(( $(awk '/MemTotal/ { print $2 }' /proc/meminfo) / 1024 - 1024 ))
cat > "$SLURM_CONF" <<EOF
ClusterName=reenacttest
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$work/munge/socket
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
JobCompType=jobcomp/filetxt
JobCompLoc=$work/jobcomp.txt
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
NodeName=$host CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
as_root env SLURM_CONF="$SLURM_CONF" slurmctld
as_root env SLURM_CONF="$SLURM_CONF" slurmd
for _ in $(seq 60); do
  sinfo -h -o %T 2>/dev/null | grep -qE '^idle' && break
  sleep 1
done
sinfo -h -o "%P %D %T %C" | sed 's/^/[slurm-test] sinfo: /' >&2
sinfo -h -o %T | grep -qE '^idle' || { say "the node never came up"; cat "$work/slurmd.log" >&2; exit 1; }

# --- the job list: pose tracks and renders of the demo clips -------------------------------------
demo=$root/demo
model=$root/models/appearance/default.pt
"$reenact" -q --threads 1 pose --model lite "$demo/source_walk.mp4" -o "$work/walk_track.npz"
cat > "$work/jobs.csv" <<EOF
id,command,video,poses,appearance,model,output
walk_lite,pose,$demo/source_walk.mp4,,,lite,tracks/walk_lite.npz
aero_lite,pose,$demo/target_aerobics.mp4,,,lite,tracks/aero_lite.npz
walk_full,pose,$demo/source_walk.mp4,,,full,tracks/walk_full.npz
render_walk,appearance render,,$work/walk_track.npz,$demo/target_aerobics.mp4,$model,render_walk.mp4
aero_full,pose,$demo/target_aerobics.mp4,,,full,tracks/aero_full.npz
render_walk_paste,appearance render,,$work/walk_track.npz,$demo/target_aerobics.mp4,$model,render_paste.mp4
EOF

say "sbatch --array=0-3 over $(($(wc -l < "$work/jobs.csv") - 1)) jobs"
job=$(cd "$root" && REENACT=$reenact sbatch --parsable --array=0-3 --cpus-per-task=1 --mem=3G \
        --output="$work/task-%A_%a.out" scripts/slurm/batch.sbatch "$work/jobs.csv" "$work/out/array")
job=${job%%;*}
shown=0
for _ in $(seq 600); do
  lines=$(squeue -h -j "$job" -o "%i %T %M %R" 2>/dev/null || true)
  [ -z "$lines" ] && break
  if [ $shown -lt 3 ]; then echo "$lines" | sed 's/^/[slurm-test] squeue: /' >&2; shown=$((shown + 1)); fi
  sleep 2
done
say "array $job finished; job completion records:"
sed 's/^/[slurm-test] jobcomp: /' "$work/jobcomp.txt" >&2 || true
bad=$(grep -c 'JobState=COMPLETED' "$work/jobcomp.txt" || true)
[ "$bad" -eq 4 ] || { say "expected 4 COMPLETED array tasks, got $bad"; cat "$work"/task-*.out >&2; exit 1; }

say "the same list unsharded, for comparison"
"$reenact" -q --threads 1 batch "$work/jobs.csv" -o "$work/out/single"
/usr/bin/python3 - "$work/out/array" "$work/out/single" <<'EOF'
import json, subprocess, sys
import numpy as np
a, b = sys.argv[1], sys.argv[2]
status = [json.loads(l) for l in open(a + "/status.jsonl")]
shards = sorted({s["shard"] for s in status})
assert [s["state"] for s in status].count("done") == 6, status
print(f"[slurm-test] array: {len(status)} jobs done in shards {', '.join(shards)}", file=sys.stderr)
same = 0
for s in status:
    rel = s["output"][len(a) + 1:]
    if rel.endswith(".npz"):
        x, y = np.load(f"{a}/{rel}"), np.load(f"{b}/{rel}")
        for k in x.files:
            if x[k].dtype.kind in "fiub":
                assert np.array_equal(x[k], y[k]), (rel, k)
    else:
        md5 = lambda p: subprocess.run(["ffmpeg", "-v", "error", "-i", p, "-f", "framemd5", "-"],
                                       capture_output=True, text=True, check=True).stdout.split("\n", 4)[-1]
        assert md5(f"{a}/{rel}") == md5(f"{b}/{rel}"), rel
    same += 1
print(f"[slurm-test] equal to the unsharded run: {same} of {len(status)} outputs", file=sys.stderr)
EOF
# --- 4 array tasks onto one target, one shared cache: one fit, the others wait for it and reuse it --
say "sbatch --array=0-3: 4 transfers onto one target, one cache ($work/cache)"
export XDG_CACHE_HOME=$work/cache   # sbatch passes the environment on: every task shares this cache
printf 'network: {resolution: 32, base_channels: 8, max_channels: 16, blocks_per_scale: 1}\nobjective: {perceptual: none}\ntraining: {steps: 2, batch: 4}\n' > "$work/tiny.yaml"
"$reenact" -q --threads 1 appearance dataset "$demo/target_aerobics.mp4" --size 32 -o "$work/tiny.npz"
"$reenact" -q --threads 1 train appearance --data "$work/tiny.npz" --config "$work/tiny.yaml" -o "$work/tiny.pt"
{
  echo "id,command,source,target,fit_appearance,options"
  for k in 1 2 3 4; do echo "fit$k,transfer,$demo/source_walk.mp4,$demo/target_aerobics.mp4,0.1,--base-appearance-model $work/tiny.pt"; done
} > "$work/fit_jobs.csv"
job=$(cd "$root" && REENACT=$reenact sbatch --parsable --array=0-3 --cpus-per-task=1 --mem=3G \
        --output="$work/fit-%A_%a.out" scripts/slurm/batch.sbatch "$work/fit_jobs.csv" "$work/out/fit")
job=${job%%;*}
for _ in $(seq 600); do
  [ -z "$(squeue -h -j "$job" 2>/dev/null || true)" ] && break
  sleep 2
done
/usr/bin/python3 - "$work/out/fit" <<'EOF'
import collections, json, subprocess, sys
out = sys.argv[1]
status = [json.loads(l) for l in open(out + "/status.jsonl")]
assert [s["state"] for s in status] == ["done"] * 4, status
how = collections.Counter(s.get("appearance_fit") for s in status)
print(f"[slurm-test] fit array: 4 tasks done, appearance {dict(how)}", file=sys.stderr)
assert how["fitted"] == 1 and how["fitted"] + how["waited"] + how["cached"] == 4, how
md5 = lambda p: subprocess.run(["ffmpeg", "-v", "error", "-i", p, "-f", "framemd5", "-"],
                               capture_output=True, text=True, check=True).stdout.split("\n", 4)[-1]
assert len({md5(s["output"]) for s in status}) == 1, "the 4 outputs differ"
print("[slurm-test] fit array: the 4 outputs are the same video", file=sys.stderr)
EOF
say "ok"
