#!/usr/bin/env bash
# README command 1: install what is missing, build, run the main job on the built-in default.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
scripts/build.sh
exec build/mealassist detect --sample --out out/demo "$@"
