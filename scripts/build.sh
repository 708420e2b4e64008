#!/usr/bin/env bash
# Configures and builds gradnav into ${GRADNAV_BUILD_DIR:-build} (Release, Ninja, ccache when present).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${GRADNAV_BUILD_DIR:-build}
# Compiler cache keyed on paths relative to the checkout, so a fresh clone elsewhere (CI) reuses it.
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=1
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE:-Release} ${GRADNAV_CMAKE_ARGS:-} >/dev/null
# Two compile jobs at most: one LibTorch translation unit needs ~1.1 GB and the machines have 2 cores.
ninja -C "$BUILD_DIR" -j "${GRADNAV_JOBS:-2}"
