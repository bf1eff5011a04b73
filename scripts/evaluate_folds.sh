#!/usr/bin/env bash
# Held-out numbers for the default preset: for K = 0, 1 train a model without fold K/2 of
# every folder (faces of one photo share a fold) and evaluate it on fold K/2 only, with the
# thesis preset and the peers on the same faces. Reports: out/folds/fold-K/report.md.
# TRAIN_ARGS go to both trainings; the docs' table (docs/evaluation.md):
#   TRAIN_ARGS="--tree-oversampling 4 --lip-levels 0" scripts/evaluate_folds.sh, then the lip
#   trees refit on each fold model as docs/evaluation.md shows
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${DATA:-../shared/data}
mkdir -p out/folds
for K in 0 1; do
  # shellcheck disable=SC2086  # TRAIN_ARGS is a list of options
  OUT=out/folds/model-$K.bin scripts/train.sh --skip-fold $K/2 ${TRAIN_ARGS:-}
  "${BUILD_DIR:-build}/mealassist" evaluate --model out/folds/model-$K.bin --fold $K/2 \
    --dataset "$DATA/afw_300w" --dataset "$DATA/helen_train_300w" --dataset "$DATA/helen_mouth_open_fantopop" \
    --dataset "$DATA/lfpw_300w_sample_superviseddescent" --report out/folds/fold-$K "$@"
done
