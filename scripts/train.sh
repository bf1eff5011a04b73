#!/usr/bin/env bash
# Trains the default preset's face alignment model (src/vision/models/face_align.bin) on the
# labelled folders, then rebuilds so the program links it in.
#   scripts/train.sh                     # a full training on all four folders
#   OUT=/tmp/m.bin scripts/train.sh --skip-fold 0/2   # a held-out-fold model (see evaluate_folds.sh)
#   scripts/train.sh --refit-open src/vision/models/face_align.bin --refit-gates 0
#                                        # only the lip trees, open score, regressor and opening trees again
#   scripts/train.sh --refit-open src/vision/models/face_align.bin --refit-gates 0 --refit-lips 0
#                                        # its lip trees kept: the open score, regressor and opening trees
# The shipped model is the third line with --opening-trees 0 (and the lip trees' defaults)
# applied to the full training of three folders (this script without helen_train_300w, commit
# a31bf8a), then the fourth line on that: its stages, 68-point trees, face score and scan gates
# are that training's, its lip trees the first refit's on all four folders, its open score,
# opening regressor and opening trees the second refit's (with the default --refine 1: on
# points refined as the detector refines them); then the fourth line once more, on that model,
# with the leaf bases' defaults (--leaf-components 32 --lip-leaf-components 16): its trees'
# leaves in bases, and its open score, regressor and opening trees trained on their points.
# Needs ../shared/data (the labelled faces) and, as extra face-free photos, Debian's
# gnome-backgrounds (installed here when missing and run as root).
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${DATA:-../shared/data}
OUT=${OUT:-src/vision/models/face_align.bin}
for d in afw_300w helen_train_300w helen_mouth_open_fantopop lfpw_300w_sample_superviseddescent dlib_examples_faces; do
  [ -d "$DATA/$d" ] || { echo "train.sh: $DATA/$d not found (set DATA=... to the labelled data)" >&2; exit 1; }
done
scripts/setup.sh   # the build's packages, opencv-doc (face-free sample photos) among them
if [ ! -d /usr/share/backgrounds/gnome ]; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -q || true
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q gnome-backgrounds
  else
    echo "train.sh: /usr/share/backgrounds/gnome missing: apt-get install gnome-backgrounds (as root)" >&2
    exit 1
  fi
fi
BIN=${BUILD_DIR:-build}/mealassist
scripts/build.sh >/dev/null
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
"$BIN" train --dataset "$DATA/helen_train_300w" --dataset "$DATA/helen_mouth_open_fantopop" \
  --dataset "$DATA/lfpw_300w_sample_superviseddescent" --dataset "$DATA/afw_300w" \
  "${NEG[@]}" --out "$OUT" "$@"
if [ "$(realpath -m "$OUT")" = "$(realpath -m src/vision/models/face_align.bin)" ]; then
  cmake -S . -B "${BUILD_DIR:-build}" >/dev/null   # picks the model up if it was missing at configure time
  scripts/build.sh >/dev/null
fi
