#!/usr/bin/env bash
# The test command: installs what is missing, builds from scratch if needed, runs every test through CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
BUILD_DIR=${GRADNAV_BUILD_DIR:-build}
cd "$BUILD_DIR"
ctest --output-on-failure -j "${GRADNAV_TEST_JOBS:-2}" "$@"
