#!/usr/bin/env bash
# Builds gradnav with AddressSanitizer + UndefinedBehaviorSanitizer (GRADNAV_SANITIZE=ON, RelWithDebInfo) and runs
# the CTest suite under them. Any sanitizer report fails the test that triggered it (UBSan does not recover).
#   scripts/sanitize.sh [--quick] [extra ctest args]
#     --quick   only the core, render and planning tests (no LibTorch), in build-asan-quick: the CI-sized run
# Env: GRADNAV_ASAN_BUILD_DIR (default build-asan, or build-asan-quick with --quick), GRADNAV_JOBS (build jobs, default 2),
#      GRADNAV_TEST_JOBS (ctest jobs, default 2). docs/reliability.md lists the times and the options below.
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
if [ "${1:-}" = "--quick" ]; then quick=1; shift; fi
JOBS=${GRADNAV_JOBS:-2}
if [ $quick = 1 ]; then
  # Its own build folder with sim/ and learn/ off, so that the `gradnav` binary the CLI tests run needs no LibTorch.
  BUILD_DIR=${GRADNAV_ASAN_BUILD_DIR:-build-asan-quick}
  modules=(-DGRADNAV_WITH_planning=ON -DGRADNAV_WITH_sim=OFF -DGRADNAV_WITH_learn=OFF)
  targets=(test_core test_render test_planning gradnav)
  filter=(-R "^(core|render|planning):")
else
  BUILD_DIR=${GRADNAV_ASAN_BUILD_DIR:-build-asan}
  modules=(-DGRADNAV_WITH_planning=ON -DGRADNAV_WITH_sim=ON -DGRADNAV_WITH_learn=ON)
  targets=(all)
  filter=()
fi
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DGRADNAV_SANITIZE=ON \
  -DGRADNAV_BUILD_TESTS=ON -DGRADNAV_WITH_render=ON "${modules[@]}" >/dev/null
start=$(date +%s)
ninja -C "$BUILD_DIR" -j "$JOBS" "${targets[@]}"
echo "[sanitize] build: $(( $(date +%s) - start )) s"

# halt_on_error + abort: a report ends the test with a failure, never a log line that passes.
# Leak checking stays on: LibTorch (CPU), OpenMP and OpenBLAS need neither detect_leaks=0 nor protect_shadow_gap=0.
export ASAN_OPTIONS=${ASAN_OPTIONS:-halt_on_error=1:abort_on_error=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
start=$(date +%s)
cd "$BUILD_DIR"
ctest --output-on-failure -j "${GRADNAV_TEST_JOBS:-2}" "${filter[@]}" "$@"
echo "[sanitize] tests: $(( $(date +%s) - start )) s"
