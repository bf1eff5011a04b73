#!/usr/bin/env bash
# README command 1: install what is missing, build the program, and run the feeding system on
# the built-in default: the synthetic stereo scene's normal meal with the simulated servo board
# on a pseudo-terminal (no hardware needed). Extra arguments go to `mealassist run`.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
TARGET=mealassist scripts/build.sh
echo "demo: running build/mealassist run --out out/run $* (about a minute; Ctrl-C retracts and stops)" >&2
build/mealassist run --out out/run "$@"
video=", video out/run/run.avi"
for a in "$@"; do [[ "$a" == "--no-video" ]] && video=""; done
echo "demo: summary out/run/summary.json, event log out/run/events.jsonl$video" >&2
