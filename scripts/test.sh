#!/usr/bin/env bash
# README command 2: install what is missing, build (warnings as errors), run the whole test suite.
# With SANITIZE=1 it also builds and runs the suite under ASan/UBSan in build-asan/.
# In CI (CI=true) or with LINT=1 it then runs scripts/lint.sh (clang-format and clang-tidy;
# docs/testing.md "Lint").
# In CI (CI=true) or with FUZZ=1 it then runs every fuzz target for FUZZ_SECONDS (default 5)
# seconds: scripts/fuzz.sh, clang with ASan + UBSan in build-fuzz/ (docs/reliability.md).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
BUILD_DIR=build scripts/build.sh -DMEALASSIST_WERROR=ON
(cd build && ctest --output-on-failure -j "$(nproc)")
if [ "${CI:-}" = "true" ] || [ "${LINT:-0}" = "1" ]; then
  BUILD_DIR=build scripts/lint.sh
fi
if [ "${SANITIZE:-0}" = "1" ]; then
  BUILD_DIR=build-asan BUILD_TYPE=RelWithDebInfo scripts/build.sh -DMEALASSIST_WERROR=ON -DMEALASSIST_SANITIZE=ON
  (cd build-asan && ctest --output-on-failure -j "$(nproc)")
fi
if [ "${CI:-}" = "true" ] || [ "${FUZZ:-0}" = "1" ]; then
  scripts/fuzz.sh "${FUZZ_SECONDS:-5}"
fi
