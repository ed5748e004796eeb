#!/usr/bin/env bash
# The real data the test suite reads (tests/data/manifest.tsv: path, origin repository, commit,
# path there, sha256), fetched from its origins on a machine with network, every file checked.
#
#   scripts/fetch-test-data.sh DIR            download what DIR lacks (or holds with a wrong checksum)
#   scripts/fetch-test-data.sh --verify DIR   only check DIR against the manifest (no network)
#
# Then run the tests with REENACT_TEST_DATA=DIR (default ../shared/data). Each file is a
# byte-for-byte copy of a file of a public GitHub repository at a pinned commit; the licence of each
# is in that repository (../shared/data/README.md sums them up). Exit 0 when every file is there
# with its checksum, 1 otherwise (the bad or missing files listed), 2 on usage.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
manifest=${REENACT_TEST_DATA_MANIFEST:-$root/tests/data/manifest.tsv}
verify_only=0
if [ "${1:-}" = "--verify" ]; then verify_only=1; shift; fi
if [ $# -ne 1 ]; then
  echo "usage: scripts/fetch-test-data.sh [--verify] DIR" >&2; exit 2
fi
dir=$1
[ -f "$manifest" ] || { echo "fetch-test-data: manifest '$manifest' not found" >&2; exit 2; }
if [ $verify_only = 1 ] && [ ! -d "$dir" ]; then
  echo "fetch-test-data: '$dir' is not a folder" >&2; exit 1
fi
mkdir -p "$dir"
if [ $verify_only = 0 ] && ! command -v curl >/dev/null; then
  echo "fetch-test-data: curl is needed to download (apt-get install curl)" >&2; exit 2
fi

fetch() {  # repo commit path dest: raw file, or the Git LFS object when raw gives its pointer
  local url="https://raw.githubusercontent.com/$1/$2/$3"
  curl -fsSL --retry 3 -o "$4" "$url" || return 1
  if head -c 40 "$4" | grep -q '^version https://git-lfs'; then
    curl -fsSL --retry 3 -o "$4" "https://media.githubusercontent.com/media/$1/$2/$3" || return 1
  fi
}

total=0 ok=0 fetched=0
bad=()
while IFS=$'\t' read -r path repo commit origin sha; do
  [ "$path" = "path" ] && continue  # header
  total=$((total + 1))
  file="$dir/$path"
  if [ -f "$file" ] && [ "$(sha256sum "$file" | cut -d' ' -f1)" = "$sha" ]; then
    ok=$((ok + 1)); continue
  fi
  if [ $verify_only = 1 ]; then
    if [ -f "$file" ]; then bad+=("$path: sha256 differs from the manifest"); else bad+=("$path: missing"); fi
    continue
  fi
  mkdir -p "$(dirname "$file")"
  part="$file.part.$$"
  if fetch "$repo" "$commit" "$origin" "$part" && [ "$(sha256sum "$part" | cut -d' ' -f1)" = "$sha" ]; then
    mv "$part" "$file"; ok=$((ok + 1)); fetched=$((fetched + 1))
  else
    rm -f "$part"; bad+=("$path: could not fetch $repo@$commit:$origin with the manifest's sha256")
  fi
done < "$manifest"

for b in ${bad[@]+"${bad[@]}"}; do echo "fetch-test-data: $b" >&2; done
echo "fetch-test-data: $ok of $total files in $dir match the manifest ($fetched fetched)"
[ ${#bad[@]} -eq 0 ]
