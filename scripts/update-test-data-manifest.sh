#!/usr/bin/env bash
# Rewrites tests/data/manifest.tsv: the files of the test data that the suite really opens, seen by
# inotify while `ctest` runs in BUILD (default build/), with their origin and sha256 taken from the
# data's own MANIFEST.tsv. Needs inotify-tools (apt-get install inotify-tools). ~15 min on 2 cores.
#
#   scripts/update-test-data-manifest.sh [BUILD]      then commit tests/data/manifest.tsv
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=$(cd "${1:-$root/build}" && pwd)
data=$(cd "${REENACT_TEST_DATA:-$root/../shared/data}" && pwd)
command -v inotifywait >/dev/null || { echo "needs inotifywait (apt-get install inotify-tools)" >&2; exit 2; }
[ -f "$data/MANIFEST.tsv" ] || { echo "$data/MANIFEST.tsv not found" >&2; exit 2; }
tmp=$(mktemp -d); trap 'kill $watcher 2>/dev/null || true; rm -rf "$tmp"' EXIT
inotifywait -m -r -e open --format '%w%f' "$data" > "$tmp/opened" 2> "$tmp/watch.log" &
watcher=$!
for _ in $(seq 300); do grep -q "Watches established" "$tmp/watch.log" && break; sleep 0.1; done
kill -0 $watcher 2>/dev/null && grep -q "Watches established" "$tmp/watch.log" ||
  { echo "inotifywait did not start: $(cat "$tmp/watch.log")" >&2; exit 1; }
# Not the manifest's own check: it reads every file the manifest already lists, so none would drop out.
(cd "$build" && ctest -j "$(nproc)" --timeout 600 --output-on-failure -E '^test_data_manifest$') ||
  echo "ctest failed: the list may lack files" >&2
sleep 1; kill $watcher
sed "s#^$data/##" "$tmp/opened" | sort -u > "$tmp/paths"
python3 - "$data/MANIFEST.tsv" "$tmp/paths" "$root/tests/data/manifest.tsv" <<'PY'
import csv, sys
rows = {r["file"]: r for r in csv.DictReader(open(sys.argv[1]), delimiter="\t")}
paths = [p.strip() for p in open(sys.argv[2]) if p.strip() in rows]
if not paths:
    sys.exit("no file of the data was seen opened: the manifest is left as it was")
with open(sys.argv[3], "w") as out:
    out.write("path\torigin_repo\torigin_commit\torigin_path\tsha256\n")
    for p in paths:
        r = rows[p]
        out.write("\t".join([p, r["origin_repo"], r["origin_commit"], r["origin_path"], r["sha256"]]) + "\n")
print(f"{len(paths)} files the tests open -> {sys.argv[3]}")
PY
