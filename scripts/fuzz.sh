#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, clang, ASan + UBSan) in build-fuzz/ and runs each for
# SECONDS_PER_TARGET seconds (default 5) from fresh seeds (fuzz/make_seeds.sh) plus the
# corpus kept in build-fuzz/corpus/<target>/ from earlier runs. Fails on the first crash, leak,
# sanitizer report or time-out; the input that caused it is kept as
# build-fuzz/artifacts/<target>-crash-... Figures per target go to build-fuzz/fuzz-summary.txt.
#   scripts/fuzz.sh          # a short run (what CI runs: 10 targets x 5 s)
#   scripts/fuzz.sh 600      # the longer run of docs/reliability.md ("Fuzzing")
#   FUZZ_TARGETS="fuzz_ics fuzz_rcb4" scripts/fuzz.sh 30   # only some targets
#   FUZZ_SEED=0 scripts/fuzz.sh 600   # a random seed (the default seed 1 makes a short run on a
#                                     # clean tree try the same inputs first every time)
#   scripts/fuzz.sh --build-only      # only configure and build the targets (scripts/test.sh
#                                     # runs this beside its own build, at the lowest priority)
# FUZZ_JOBS targets run at the same time (default JOBS, default the number of cores), each its
# own single-threaded process for its full SECONDS_PER_TARGET; the summary keeps the order of
# TARGETS.
set -euo pipefail
cd "$(dirname "$0")/.."
build_only=0
if [ "${1:-}" = "--build-only" ]; then build_only=1; shift; fi
SECONDS_PER_TARGET=${1:-5}
BUILD=${FUZZ_BUILD_DIR:-build-fuzz}
JOBS=${JOBS:-$(nproc)}
FUZZ_JOBS=${FUZZ_JOBS:-$JOBS}
SEED=${FUZZ_SEED:-1}

build_start=$(date +%s)
if [ ! -f "$BUILD/CMakeCache.txt" ]; then
  cmake -S . -B "$BUILD" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DMEALASSIST_FUZZ=ON -DMEALASSIST_BUILD_TESTS=OFF -DMEALASSIST_BUILD_BENCH=OFF >/dev/null
fi
cmake --build "$BUILD" -j "$JOBS" --target fuzz_targets
echo "fuzz: targets built in $(($(date +%s) - build_start)) s" >&2
[ $build_only -eq 1 ] && exit 0
fuzz/make_seeds.sh "$BUILD/seeds"

TARGETS=${FUZZ_TARGETS:-"fuzz_image fuzz_pts fuzz_dataset_csv fuzz_dataset_xml fuzz_calibration fuzz_run_config fuzz_scene fuzz_ics fuzz_rcb4 fuzz_model"}
mkdir -p "$BUILD/artifacts" "$BUILD/logs"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
summary="$BUILD/fuzz-summary.txt"
# run_target T: runs one target; when it passes, writes its summary row to $BUILD/logs/T.row.
run_target() {
  local t=$1 corpus="$BUILD/corpus/$1" log="$BUILD/logs/$1.log" max_len=4096
  local start end execs rate last cov files
  mkdir -p "$corpus"
  case $t in
    fuzz_image) max_len=65536 ;;
    fuzz_dataset_xml | fuzz_dataset_csv | fuzz_model) max_len=16384 ;;
  esac
  start=$(date +%s)
  if ! "$BUILD/fuzz/$t" -max_total_time="$SECONDS_PER_TARGET" -timeout=10 -rss_limit_mb=2048 -seed="$SEED" \
      -max_len="$max_len" -print_final_stats=1 -artifact_prefix="$BUILD/artifacts/$t-" \
      "$corpus" "$BUILD/seeds/$t" >"$log" 2>&1; then
    return 1
  fi
  end=$(date +%s)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  last=$(grep -E '^#[0-9]+' "$log" | tail -1 || true)
  cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$last")
  files=$(sed -n 's/.* corp: \([0-9]*\/[0-9a-zA-Z]*\).*/\1/p' <<<"$last")
  printf '%-18s %10s %8s %12s %6s %7s\n' "$t" "${execs:-?}" "${rate:-?}" "$files" "${cov:-?}" \
    "$((end - start))" >"$BUILD/logs/$t.row"
}
for t in $TARGETS; do rm -f "$BUILD/logs/$t.row"; done
running=0
for t in $TARGETS; do
  if [ "$running" -ge "$FUZZ_JOBS" ]; then
    wait -n || true
    running=$((running - 1))
  fi
  echo "fuzz: $t for ${SECONDS_PER_TARGET} s" >&2
  run_target "$t" &
  running=$((running + 1))
done
wait || true
printf '%-18s %10s %8s %12s %6s %7s\n' target executions exec/s corpus cov seconds >"$summary"
failed=0
passed_count=0
failed_count=0
for t in $TARGETS; do
  if [ -f "$BUILD/logs/$t.row" ]; then
    cat "$BUILD/logs/$t.row" >>"$summary"
    passed_count=$((passed_count + 1))
    continue
  fi
  log="$BUILD/logs/$t.log"
  echo "fuzz: $t FAILED (log $log):" >&2
  grep -E -A25 'ERROR|runtime error|deadly signal|Test unit written' "$log" | head -60 >&2 || tail -40 "$log" >&2
  failed=1
  failed_count=$((failed_count + 1))
done
cat "$summary"
echo "fuzz: $passed_count passed, $failed_count failed"
if [ "$failed" -ne 0 ]; then
  echo "fuzz: a target failed; reproduce with $BUILD/fuzz/<target> $BUILD/artifacts/<file>" >&2
  exit 1
fi
