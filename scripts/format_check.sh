#!/usr/bin/env bash
# Checks that the C++ files tracked by git are formatted as .clang-format says
# (clang-format --dry-run --Werror), leaving out the files listed in scripts/format_exclude.txt.
#   scripts/format_check.sh            check every tracked C++ file not excluded (exit 1 if any differ)
#   scripts/format_check.sh --fix      format them in place
#   scripts/format_check.sh [--fix] FILE...   only these files (excluded or not)
# CLANG_FORMAT=clang-format-N picks another clang-format.
set -euo pipefail
cd "$(dirname "$0")/.."
CLANG_FORMAT=${CLANG_FORMAT:-clang-format}
fix=0
if [ "${1:-}" = "--fix" ]; then fix=1; shift; fi
command -v "$CLANG_FORMAT" >/dev/null || { echo "format_check: $CLANG_FORMAT not found (scripts/setup.sh installs it)" >&2; exit 1; }

files=()
if [ $# -gt 0 ]; then
  files=("$@")
else
  mapfile -t patterns < <(grep -v '^[[:space:]]*\(#\|$\)' scripts/format_exclude.txt)
  while IFS= read -r f; do
    skip=0
    for p in "${patterns[@]}"; do
      # shellcheck disable=SC2053  # the pattern is a glob on purpose
      if [[ $f == $p ]]; then skip=1; break; fi
    done
    [ $skip -eq 0 ] && files+=("$f")
  done < <(git ls-files '*.cpp' '*.hpp' '*.h')
fi

if [ $fix -eq 1 ]; then
  "$CLANG_FORMAT" -i "${files[@]}"
  echo "format_check: formatted ${#files[@]} files"
  exit 0
fi
if ! "$CLANG_FORMAT" --dry-run --Werror "${files[@]}" 2>/tmp/format_check.$$; then
  grep -o '^[^:]*:[0-9]*:[0-9]*: error' /tmp/format_check.$$ | cut -d: -f1 | sort | uniq -c |
    awk '{printf "format_check: %s: %d places differ from .clang-format\n", $2, $1}' >&2
  rm -f /tmp/format_check.$$
  echo "format_check: run scripts/format_check.sh --fix FILE... to format them" >&2
  exit 1
fi
rm -f /tmp/format_check.$$
echo "format_check: ${#files[@]} files formatted as .clang-format says"
