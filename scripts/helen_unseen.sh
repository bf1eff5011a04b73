#!/usr/bin/env bash
# The HELEN training faces of ../shared/data/helen_train_300w whose photo the shipped model
# never saw: every face except those whose HELEN photo id (the file name up to the first '_')
# also names a crop of helen_mouth_open_fantopop, the HELEN-derived folder `scripts/train.sh`
# trains on. Writes out/helen_unseen/ (symbolic links to the images and their .pts) and
# prints how many faces it kept; then, for example:
#   build/mealassist evaluate --dataset out/helen_unseen --preset default --report out/helen_unseen_report
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${DATA:-../shared/data}
SRC="$DATA/helen_train_300w/images_and_pts"
CSV="$DATA/helen_mouth_open_fantopop/data/annotations.csv"
OUT=${OUT:-out/helen_unseen}
[ -d "$SRC" ] || { echo "helen_unseen.sh: $SRC not found (set DATA=...)" >&2; exit 1; }
[ -f "$CSV" ] || { echo "helen_unseen.sh: $CSV not found (set DATA=...)" >&2; exit 1; }
rm -rf "$OUT"
mkdir -p "$OUT/images_and_pts"
cp "$DATA/helen_train_300w/SOURCE.txt" "$OUT/SOURCE.txt"
seen=$(tail -n +2 "$CSV" | cut -d, -f1 | sed 's/_.*//' | sort -u)
kept=0
dropped=0
for pts in "$SRC"/*.pts; do
  name=$(basename "$pts" .pts)
  if grep -qx "${name%%_*}" <<<"$seen"; then
    dropped=$((dropped + 1))
    continue
  fi
  ln -s "$(realpath "$pts")" "$OUT/images_and_pts/$name.pts"
  ln -s "$(realpath "${pts%.pts}.jpg")" "$OUT/images_and_pts/$name.jpg"
  kept=$((kept + 1))
done
echo "helen_unseen.sh: $kept faces kept in $OUT, $dropped left out (their photo is in helen_mouth_open_fantopop)"
