#!/usr/bin/env bash
# README command 2: install what is missing, build (warnings as errors), run the whole test suite.
# With SANITIZE=1 it also builds and runs the suite under ASan/UBSan in build-asan/.
# In CI (CI=true) or with LINT=1 it then runs scripts/lint.sh (clang-format and clang-tidy;
# docs/testing.md "Lint").
# In CI (CI=true) or with FUZZ=1 it then runs every fuzz target for FUZZ_SECONDS (default 5)
# seconds: scripts/fuzz.sh, clang with ASan + UBSan in build-fuzz/ (docs/reliability.md).
# Each step prints its wall time when it ends ("test.sh: build 301 s"), the last line sums them.
set -euo pipefail
cd "$(dirname "$0")/.."
started=$SECONDS
step_start=$SECONDS
steps=""
step_done() {
  local took=$((SECONDS - step_start))
  echo "test.sh: $1 $took s"
  steps="${steps:+$steps, }$1 $took"
  step_start=$SECONDS
}
fuzz=0
if [ "${CI:-}" = "true" ] || [ "${FUZZ:-0}" = "1" ]; then fuzz=1; fi
scripts/setup.sh
step_done setup
# The clang build of the fuzz targets (build-fuzz/) runs beside the build, the tests and lint,
# at the lowest priority (nice 19): it takes the CPU that they leave idle (configuring,
# linking, tests that wait on a timer or a pipe), and scripts/fuzz.sh finds it done. It is a
# session of its own (setsid, so that one kill ends all of it), and Linux's autogroup
# scheduling gives every session an equal share whatever its processes' nice values: the
# session's own autogroup gets nice 19 too, else the build would take half the CPU from the
# tests.
fuzz_build=""
fuzz_log="${FUZZ_BUILD_DIR:-build-fuzz}/build.log"
if [ $fuzz -eq 1 ]; then
  mkdir -p "$(dirname "$fuzz_log")"
  setsid sh -c '{ echo 19 >/proc/self/autogroup; } 2>/dev/null; exec nice -n 19 scripts/fuzz.sh --build-only' \
    >"$fuzz_log" 2>&1 &
  fuzz_build=$!
  trap '[ -z "$fuzz_build" ] || kill -- "-$fuzz_build" 2>/dev/null || true' EXIT
fi
BUILD_DIR=build scripts/build.sh -DMEALASSIST_WERROR=ON
step_done build
(cd build && ctest --output-on-failure -j "$(nproc)")
step_done tests
if [ "${CI:-}" = "true" ] || [ "${LINT:-0}" = "1" ]; then
  BUILD_DIR=build scripts/lint.sh
  step_done lint
fi
if [ "${SANITIZE:-0}" = "1" ]; then
  BUILD_DIR=build-asan BUILD_TYPE=RelWithDebInfo scripts/build.sh -DMEALASSIST_WERROR=ON -DMEALASSIST_SANITIZE=ON
  step_done asan-build
  (cd build-asan && ctest --output-on-failure -j "$(nproc)")
  step_done asan-tests
fi
if [ $fuzz -eq 1 ]; then
  if ! wait "$fuzz_build"; then
    fuzz_build=""
    echo "test.sh: building the fuzz targets failed ($fuzz_log):" >&2
    tail -60 "$fuzz_log" >&2
    exit 1
  fi
  fuzz_build=""
  grep '^fuzz: targets built' "$fuzz_log" || true
  scripts/fuzz.sh "${FUZZ_SECONDS:-5}"
  step_done fuzz
fi
echo "test.sh: $((SECONDS - started)) s in all ($steps)"
