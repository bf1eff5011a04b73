#!/usr/bin/env bash
# The style checks (docs/testing.md "Lint"): scripts/format_check.sh (clang-format on every
# C++ file not in scripts/format_exclude.txt), scripts/function_length.py (no function over
# 100 lines without a "// long function: <reason>" comment at its top), then clang-tidy
# (.clang-tidy) on the source files of LINT_DIRS with the build's compile_commands.json, two
# files at a time.
# clang-tidy fails only on warnings that are new: scripts/tidy_baseline.txt holds how many
# warnings of each check each file had when it was written ("COUNT FILE CHECK"); more than
# that in a file is a failure, the same or fewer passes.
#   scripts/lint.sh                     both checks (needs BUILD_DIR configured, default build)
#   scripts/lint.sh --update-baseline   rewrite the baseline from the current warnings
# LINT_DIRS (default "src/common src/servo src/arm src/control src/vision": the files that
# include no OpenCV, about 2 min of CPU), BUILD_DIR, JOBS (default 2), CLANG_TIDY (default clang-tidy).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
JOBS=${JOBS:-2}
CLANG_TIDY=${CLANG_TIDY:-clang-tidy}
LINT_DIRS=${LINT_DIRS:-src/common src/servo src/arm src/control src/vision}
BASELINE=scripts/tidy_baseline.txt
update=0
[ "${1:-}" = "--update-baseline" ] && update=1

status=0
scripts/format_check.sh || status=1
python3 scripts/function_length.py || status=1

command -v "$CLANG_TIDY" >/dev/null || { echo "lint: $CLANG_TIDY not found (scripts/setup.sh installs it)" >&2; exit 1; }
if [ ! -f "$BUILD_DIR/compile_commands.json" ]; then
  echo "lint: no $BUILD_DIR/compile_commands.json: configure first (scripts/build.sh)" >&2
  exit 1
fi
# shellcheck disable=SC2086  # LINT_DIRS is a list
mapfile -t files < <(git ls-files $LINT_DIRS | grep '\.cpp$')
log=$(mktemp)
trap 'rm -f "$log" "$log.counts"' EXIT
start=$(date +%s)
# -p: the flags of the build; --quiet: no "N warnings generated" noise. Warnings of headers
# are reported by HeaderFilterRegex (.clang-tidy) under the header's name.
printf '%s\n' "${files[@]}" |
  xargs -P "$JOBS" -I{} "$CLANG_TIDY" -p "$BUILD_DIR" --quiet {} 2>/dev/null >"$log" || true
elapsed=$(( $(date +%s) - start ))
root="$(pwd)/"
# "COUNT FILE CHECK" for every warning, paths from the project root, deduplicated per place
# (a header's warning comes once per file that includes it).
grep -E '^[^ ]+:[0-9]+:[0-9]+: warning: .*\[[a-z0-9.,-]+\]$' "$log" |
  sed -E "s|^${root}||; s|^([^:]+):([0-9]+):([0-9]+): warning: .*\[([a-z0-9.,-]+)\]$|\1:\2:\3 \1 \4|" |
  sort -u | awk '{print $2, $3}' | sort | uniq -c | awk '{print $1, $2, $3}' >"$log.counts"
total=$(awk '{s += $1} END {print s + 0}' "$log.counts")
echo "lint: clang-tidy on ${#files[@]} files in ${elapsed} s: $total warnings"

if [ $update -eq 1 ]; then
  {
    echo "# clang-tidy warnings accepted when scripts/lint.sh --update-baseline last ran: COUNT FILE CHECK."
    echo "# scripts/lint.sh fails when a file has more warnings of a check than this. Lower it"
    echo "# (--update-baseline) when warnings are fixed."
    # the lines of files not checked this time are kept
    {
      if [ -f "$BASELINE" ]; then
        awk 'NR == FNR { checked[$0] = 1; next } !/^#/ && !($2 in checked)' \
          <(printf '%s\n' "${files[@]}") "$BASELINE"
      fi
      cat "$log.counts"
    } | sort -k2,2 -k3,3
  } >"$BASELINE.new"
  mv "$BASELINE.new" "$BASELINE"
  echo "lint: wrote $BASELINE"
  exit $status
fi
# Compare with the baseline: every (file, check) above its accepted count is new.
new=$(awk 'NR == FNR { if ($1 !~ /^#/) base[$2 " " $3] = $1; next }
           { k = $2 " " $3; if ($1 > (k in base ? base[k] : 0))
               printf "  %s: %d %s warnings (baseline %d)\n", $2, $1, $3, (k in base ? base[k] : 0) }' \
      "$BASELINE" "$log.counts")
if [ -n "$new" ]; then
  echo "lint: new clang-tidy warnings:" >&2
  echo "$new" >&2
  echo "lint: the warnings themselves:" >&2
  while read -r _ f check; do
    grep -E "^(${root})?${f}:[0-9]+:[0-9]+: warning: .*\[${check}\]$" "$log" | sed "s|^${root}||" | sort -u >&2
  done < <(echo "$new" | sed -E 's/^  ([^:]+): [0-9]+ ([^ ]+) warnings.*/0 \1 \2/')
  status=1
fi
[ $status -eq 0 ] && echo "lint: ok"
exit $status
