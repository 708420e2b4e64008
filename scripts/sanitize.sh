#!/usr/bin/env bash
# Builds gradnav with AddressSanitizer + UndefinedBehaviorSanitizer (GRADNAV_SANITIZE=ON, RelWithDebInfo) and runs
# the CTest suite under them. Any sanitizer report fails the test that triggered it (UBSan does not recover).
#   scripts/sanitize.sh [--quick] [extra ctest args]
#     --quick   only the render and planning tests (no LibTorch): the CI-sized run
# Env: GRADNAV_ASAN_BUILD_DIR (default build-asan), GRADNAV_JOBS (build jobs, default 2),
#      GRADNAV_TEST_JOBS (ctest jobs, default 2). docs/reliability.md lists the times and the options below.
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
if [ "${1:-}" = "--quick" ]; then quick=1; shift; fi
BUILD_DIR=${GRADNAV_ASAN_BUILD_DIR:-build-asan}
JOBS=${GRADNAV_JOBS:-2}

cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DGRADNAV_SANITIZE=ON \
  -DGRADNAV_BUILD_TESTS=ON -DGRADNAV_WITH_render=ON -DGRADNAV_WITH_planning=ON -DGRADNAV_WITH_sim=ON \
  -DGRADNAV_WITH_learn=ON >/dev/null
if [ $quick = 1 ]; then
  targets=(test_render test_planning gradnav)
  filter=(-R "^(render|planning): ")
else
  targets=(all)
  filter=()
fi
start=$(date +%s)
ninja -C "$BUILD_DIR" -j "$JOBS" "${targets[@]}"
echo "[sanitize] build: $(( $(date +%s) - start )) s"

# halt_on_error + abort: a report ends the test with a failure, never a log line that passes.
# detect_leaks=0 only where needed: see docs/reliability.md (LibTorch and OpenMP keep process-lifetime
# allocations that LeakSanitizer reports as leaks).
export ASAN_OPTIONS=${ASAN_OPTIONS:-halt_on_error=1:abort_on_error=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
start=$(date +%s)
cd "$BUILD_DIR"
ctest --output-on-failure -j "${GRADNAV_TEST_JOBS:-2}" "${filter[@]}" "$@"
echo "[sanitize] tests: $(( $(date +%s) - start )) s"
