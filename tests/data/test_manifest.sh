#!/usr/bin/env bash
# The test data against tests/data/manifest.tsv (scripts/fetch-test-data.sh --verify): the data in
# use must match every row; and the check itself must catch what it is for — a copy with one file
# changed and one missing fails, naming both.
#   tests/data/test_manifest.sh SOURCE DATA
set -euo pipefail
src=$1 data=$2
"$src/scripts/fetch-test-data.sh" --verify "$data"

tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
head -4 "$src/tests/data/manifest.tsv" > "$tmp/manifest.tsv"   # the header and three files
mapfile -t rows < <(tail -n +2 "$tmp/manifest.tsv" | cut -f1)
for p in "${rows[@]:0:2}"; do mkdir -p "$tmp/copy/$(dirname "$p")"; cp "$data/$p" "$tmp/copy/$p"; done
printf 'x' >> "$tmp/copy/${rows[1]}"
rc=0
REENACT_TEST_DATA_MANIFEST=$tmp/manifest.tsv "$src/scripts/fetch-test-data.sh" --verify "$tmp/copy" 2> "$tmp/err" || rc=$?
[ $rc -eq 1 ] || { echo "FAIL: a changed and a missing file gave exit $rc, not 1"; exit 1; }
grep -q "${rows[1]}: sha256 differs" "$tmp/err" || { echo "FAIL: the changed file is not named"; cat "$tmp/err"; exit 1; }
grep -q "${rows[2]}: missing" "$tmp/err" || { echo "FAIL: the missing file is not named"; cat "$tmp/err"; exit 1; }
if grep -q "${rows[0]}" "$tmp/err"; then echo "FAIL: the intact file is reported"; cat "$tmp/err"; exit 1; fi
echo "manifest check catches a changed and a missing file"
