#!/usr/bin/env bash
# The whole test suite built with AddressSanitizer + UndefinedBehaviorSanitizer (`make test-asan`):
# every target of the project (io, pose, behavior, appearance, pipeline, the reenact binary the CLI
# tests run, the test binaries) compiled with -fsanitize=address,undefined -fno-sanitize-recover=all
# in build-asan/ (GCC; its sanitizer runtimes come with g++), then ctest. The first sanitizer report
# ends the process with a non-zero exit, so the test that caused it fails and shows the report.
# Third-party libraries (LibTorch, OpenCV, FFmpeg, OpenMP) are not instrumented: errors inside them
# are not seen, and the leaks they keep until exit are suppressed (scripts/asan/lsan.supp).
#
#   scripts/test_asan.sh                   build what changed, run every test
#   scripts/test_asan.sh -R Signals        ctest arguments pass through
# Environment: REENACT_ASAN_BUILD (default build-asan), JOBS (default nproc).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${REENACT_ASAN_BUILD:-$root/build-asan}
jobs=${JOBS:-$(nproc)}
if [ ! -f "$build/build.ninja" ]; then
  # -O1: ASan's advice (readable reports, fast enough); the same code paths as the Release build.
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
    -DREENACT_SANITIZE=ON -DREENACT_BUILD_BENCH=OFF
fi
ninja -C "$build" -j "$jobs"
# halt_on_error / abort: a report is a failed test, not a warning in a log nobody reads.
# detect_stack_use_after_return costs 2x stack; left off. Leaks: on, minus the suppressed libraries.
export ASAN_OPTIONS=${ASAN_OPTIONS:-halt_on_error=1:abort_on_error=0:detect_leaks=1:strict_string_checks=1:check_initialization_order=1:detect_odr_violation=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$root/scripts/asan/lsan.supp:print_suppressions=0}
cd "$build"
start=$(date +%s)
status=0
ctest --output-on-failure -j "$jobs" --timeout 1800 "$@" || status=$?
echo "test-asan: $(( $(date +%s) - start )) s, ctest exit $status" >&2
exit $status
