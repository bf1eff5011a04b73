#!/usr/bin/env bash
# Trains the default preset's face alignment model (src/vision/models/face_align.bin) on the
# four labelled folders, then rebuilds so the program links it in.
#   scripts/train.sh                     # the shipped model (about 60 min on 2 cores)
#   OUT=/tmp/m.bin scripts/train.sh --skip-fold 0/2   # a held-out fold model (see evaluate_folds.sh)
#   scripts/train.sh --refit-open src/vision/models/face_align.bin --refit-gates 0
#                                        # one run: MODEL's lip trees, open score, regressor and opening trees again
#   scripts/train.sh --refit-open src/vision/models/face_align.bin --refit-gates 0 --refit-lips 0
#                                        # one run: MODEL's lip trees kept: its open score, regressor and opening trees
# Without --refit-open it trains in two runs, the shipped model's recipe: first the stages, the
# 68-point trees (leaves in bases), the face score and the scan gates (--lip-levels 0
# --opening-trees 0), then `--refit-open` on that model with its gates kept: the lip trees, the
# open score, the opening regressor and the opening trees, trained on the finished trees' points
# (refined as the detector refines them). Every run gets TRAIN_DEFAULTS (900 drawn faces, 4 of
# dlib's extra start shapes per window) unless the caller gives the same option; the caller's
# options go to both runs (--lip-levels and --opening-trees to the second only). (The shipped
# model's first run, and its fold models', labelled the drawn faces' mouths where the mean
# shape's fit put them, before eval::drawn_face_points moved them onto the drawn mouth: the
# code of commit 8a0206a; its second run is this code's.)
# Needs ../shared/data (the labelled faces) and, as extra face-free photos, Debian's
# gnome-backgrounds (installed here when missing and run as root).
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${DATA:-../shared/data}
OUT=${OUT:-src/vision/models/face_align.bin}
for d in afw_300w helen_train_300w helen_mouth_open_fantopop lfpw_300w_sample_superviseddescent dlib_examples_faces; do
  [ -d "$DATA/$d" ] || { echo "train.sh: $DATA/$d not found (set DATA=... to the labelled data)" >&2; exit 1; }
done
BIN=${BUILD_DIR:-build}/mealassist
# the packages, the face-free photos and the build (TRAIN_PREREQS_DONE=1: the caller ran it)
[ "${TRAIN_PREREQS_DONE:-0}" = 1 ] || scripts/train_prereqs.sh
# Face-free photos for the face score: OpenCV samples NOT in evaluate's face-free list (those
# stay unseen for the false-face test), GNOME's backgrounds, dlib's dog photo.
S=/usr/share/doc/opencv-doc/examples/data
NEG=()
for f in aloeL.jpg aloeR.jpg box_in_scene.png cards.png LinuxLogo.jpg WindowsLogo.jpg ellipses.jpg \
         notes.png pic1.png pic2.png pic3.png pic4.png pic5.png pic6.png sudoku.png templ.png \
         opencv-logo.png left.jpg right.jpg; do
  NEG+=(--negatives "$S/$f")
done
NEG+=(--negatives /usr/share/backgrounds/gnome --negatives "$DATA/dlib_examples_faces/dogs.jpg")
DATASETS=(--dataset "$DATA/helen_train_300w" --dataset "$DATA/helen_mouth_open_fantopop"
          --dataset "$DATA/lfpw_300w_sample_superviseddescent" --dataset "$DATA/afw_300w")
given() { local o=$1; shift; for a in "$@"; do if [ "$a" = "$o" ]; then return 0; fi; done; return 1; }
read -r -a D <<<"${TRAIN_DEFAULTS---synthetic 900 --tree-oversampling 4}"
DEFAULTS=()
for ((i = 0; i + 1 < ${#D[@]}; i += 2)); do   # a default the caller gives is the caller's
  given "${D[i]}" "$@" || DEFAULTS+=("${D[i]}" "${D[i + 1]}")
done
refit=0
given --refit-open "$@" && refit=1
if [ $refit = 1 ]; then
  "$BIN" train "${DATASETS[@]}" "${NEG[@]}" "${DEFAULTS[@]}" --out "$OUT" "$@"
else
  TREES="$OUT.trees.tmp"
  trap 'rm -f "$TREES"' EXIT
  FIRST=()   # the caller's options without the lip trees' and opening trees' counts (run two's)
  args=("$@")
  for ((i = 0; i < ${#args[@]}; i++)); do
    case "${args[i]}" in
      --lip-levels | --opening-trees) i=$((i + 1)) ;;
      *) FIRST+=("${args[i]}") ;;
    esac
  done
  "$BIN" train "${DATASETS[@]}" "${NEG[@]}" "${DEFAULTS[@]}" --out "$TREES" "${FIRST[@]}" \
    --lip-levels 0 --opening-trees 0
  "$BIN" train "${DATASETS[@]}" "${NEG[@]}" "${DEFAULTS[@]}" --out "$OUT" "$@" \
    --refit-open "$TREES" --refit-gates 0
fi
if [ "$(realpath -m "$OUT")" = "$(realpath -m src/vision/models/face_align.bin)" ]; then
  cmake -S . -B "${BUILD_DIR:-build}" >/dev/null   # picks the model up if it was missing at configure time
  scripts/build.sh >/dev/null
fi
