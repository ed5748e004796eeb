#!/usr/bin/env bash
# Installed reenact, away from the tree it was built in: `cmake --install BUILD` into a temporary
# prefix, then — in a private mount namespace where the source tree (and the build tree, when it
# lies elsewhere) is hidden behind an empty tmpfs, as if renamed away, without disturbing the tests
# running beside this one — the installed binary reports its data folder and re-enacts the
# installed demo pair with every model left to its default (behavior and pose models from the
# prefix; the shipped appearance model, fine-tuned on the target for 6 s, from the prefix too).
#   tests/install/test_install.sh BUILD SOURCE
set -euo pipefail
build=$(cd "$1" && pwd) src=$(cd "$2" && pwd)
say() { printf '[install-test] %s\n' "$*"; }
tmp=$(mktemp -d /tmp/reenact-install.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
prefix=$tmp/prefix
cmake --install "$build" --prefix "$prefix" > "$tmp/install.log"
say "installed $(find "$prefix" -type f | wc -l) files, $(du -sh "$prefix" | cut -f1), into $prefix"
# No path of the source tree may be compiled in (defaults, __FILE__ of assertions).
if grep -aq "$src/" "$prefix/bin/reenact"; then
  say "FAIL: the binary holds '$src/': $(grep -ao "$src/[^[:space:]]*" "$prefix/bin/reenact" | head -3 | tr '\n' ' ')"; exit 1
fi

export PREFIX=$prefix SRC=$src BUILD=$build TMP=$tmp
# Root makes a mount namespace of its own; anyone else an unprivileged user namespace with one.
ns=(unshare --mount --propagation private)
[ "$(id -u)" -eq 0 ] || ns=(unshare --user --map-root-user --mount --propagation private)
if ! "${ns[@]}" true 2>/dev/null; then  # e.g. a container without CAP_SYS_ADMIN: ctest reports it skipped
  say "SKIP: cannot make a mount namespace (${ns[*]}) to hide the source tree"; exit 77
fi
"${ns[@]}" bash -euo pipefail -c '
  mount -t tmpfs -o size=1m reenact-hidden "$SRC"
  case "$BUILD/" in "$SRC"/*) ;; *) mount -t tmpfs -o size=1m reenact-hidden "$BUILD" ;; esac
  [ -z "$(ls -A "$SRC")" ] || { echo "[install-test] FAIL: $SRC still visible"; exit 1; }
  unset REENACT_DATA_DIR REENACT_MODELS_DIR REENACT_BEHAVIOR_MODEL REENACT_APPEARANCE_MODEL
  export XDG_CACHE_HOME=$TMP/cache
  cd /
  version=$("$PREFIX/bin/reenact" --version)
  echo "$version" | sed "s/^/[install-test] /"
  echo "$version" | grep -qx "  data:   $PREFIX/share/reenact" || { echo "[install-test] FAIL: data folder is not the prefix"; exit 1; }
  demo=$PREFIX/share/reenact/demo
  "$PREFIX/bin/reenact" -q --threads 2 transfer "$demo/source_walk.mp4" "$demo/target_aerobics.mp4" \
      -o "$TMP/out.mp4" --fit-appearance 0.1 --json > "$TMP/transfer.json"
  frames=$("$PREFIX/bin/reenact" info "$TMP/out.mp4" --json | python3 -c "import json,sys; print(json.load(sys.stdin)[\"frame_count\"])")
  echo "[install-test] transfer from the installed tree: $TMP/out.mp4, $frames frames"
  [ "$frames" -gt 0 ]
'
say "ok"
