#!/usr/bin/env bash
# Installs every Debian package that the build, the tests and the demo need, and the
# dashboard's browser test's npm package (playwright-core, package-lock.json) into
# node_modules/ when that is missing. clang and libclang-rt-dev are for the fuzz targets
# (scripts/fuzz.sh): -fsanitize=fuzzer links libclang_rt.fuzzer, which Debian's clang only
# recommends. clang-format and clang-tidy are for scripts/lint.sh.
# Idempotent: when everything is present it only checks and returns (well under a second).
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config git
  libopencv-dev opencv-data opencv-doc
  libdlib-dev libdlib-data libblas-dev liblapack-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  nlohmann-json3-dev libcpp-httplib-dev libtomlplusplus-dev
  chromium
  clang libclang-rt-dev clang-format clang-tidy
)

# One dpkg-query for all packages; anything not reported as installed is missing.
installed=$(dpkg-query -W -f='${Package} ${Status}\n' "${PACKAGES[@]}" 2>/dev/null | awk '/install ok installed/ {print $1}' || true)
missing=()
for p in "${PACKAGES[@]}"; do
  grep -qx "$p" <<<"$installed" || missing+=("$p")
done
# node and npm: Debian's packages, unless a node (with its npm) is installed otherwise.
command -v node >/dev/null 2>&1 || missing+=(nodejs)
command -v npm >/dev/null 2>&1 || missing+=(npm)

root="$(cd "$(dirname "$0")/.." && pwd)"
npm_packages() {
  if [ ! -d "$root/node_modules/playwright-core" ]; then
    echo "setup: npm ci (playwright-core for the dashboard's browser test)" >&2
    (cd "$root" && npm ci --no-audit --no-fund --loglevel=error)
  fi
}

if [ ${#missing[@]} -eq 0 ]; then
  npm_packages
  exit 0
fi

echo "setup: installing ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
    echo "setup: need root (or sudo) to install: ${missing[*]}" >&2; exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
npm_packages
