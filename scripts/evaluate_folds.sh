#!/usr/bin/env bash
# Held-out numbers for the default preset: for K = 0, 1 train a model without fold K/2 of
# every folder (faces of one photo share a fold; scripts/train.sh's recipe, the two trainings
# side by side with one thread each, about 40 min on 2 cores) and evaluate it on fold K/2
# only, with the thesis preset and the peers on the same faces.
# Models: out/folds/model-K.bin; reports: out/folds/fold-K/report.md. TRAIN_ARGS go to both
# trainings, the other arguments to both evaluations.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${DATA:-../shared/data}
mkdir -p out/folds
scripts/train_prereqs.sh   # once, for both trainings
pids=()
for K in 0 1; do
  # shellcheck disable=SC2086  # TRAIN_ARGS is a list of options
  TRAIN_PREREQS_DONE=1 OUT=out/folds/model-$K.bin scripts/train.sh --skip-fold $K/2 --threads 1 ${TRAIN_ARGS:-} \
    >out/folds/train-$K.log 2>&1 &
  pids+=($!)
done
for K in 0 1; do
  wait "${pids[K]}" || { echo "evaluate_folds.sh: training fold $K failed: out/folds/train-$K.log" >&2; exit 1; }
done
for K in 0 1; do
  "${BUILD_DIR:-build}/mealassist" evaluate --model out/folds/model-$K.bin --fold $K/2 \
    --dataset "$DATA/afw_300w" --dataset "$DATA/helen_train_300w" --dataset "$DATA/helen_mouth_open_fantopop" \
    --dataset "$DATA/lfpw_300w_sample_superviseddescent" --report out/folds/fold-$K "$@"
done
