#!/usr/bin/env bash
# What scripts/train.sh needs before it trains: the build's packages (opencv-doc's sample photos
# among them), Debian's gnome-backgrounds (extra face-free photos; installed when missing and
# run as root) and the built program.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh   # the build's packages, opencv-doc (face-free sample photos) among them
if [ ! -d /usr/share/backgrounds/gnome ]; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -q || true
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q gnome-backgrounds
  else
    echo "train_prereqs.sh: /usr/share/backgrounds/gnome missing: apt-get install gnome-backgrounds (as root)" >&2
    exit 1
  fi
fi
scripts/build.sh >/dev/null
