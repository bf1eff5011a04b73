#!/usr/bin/env bash
# Configures and builds into ${BUILD_DIR:-build} (Release). Extra arguments go to cmake configure.
# TARGET=name builds only that target (and what it needs), e.g. TARGET=mealassist.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
JOBS=${JOBS:-$(nproc)}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=${BUILD_TYPE:-Release} "$@" >/dev/null
if [ -n "${TARGET:-}" ]; then
  cmake --build "$BUILD_DIR" -j "$JOBS" --target "$TARGET"
else
  cmake --build "$BUILD_DIR" -j "$JOBS"
fi
