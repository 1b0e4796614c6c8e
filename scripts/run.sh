#!/usr/bin/env bash
# scripts/run.sh demo|test|build - the whole set-up on a fresh Debian 12 machine:
# installs the Debian packages that are missing, configures and builds, then
# runs `tlbf demo` (demo) or every test under ctest (test).
#
# Environment: BUILD_DIR (default build), TLBF_WERROR=ON|OFF,
# TLBF_SANITIZE=ON|OFF (AddressSanitizer + UBSan), CMAKE_BUILD_TYPE,
# TLBF_REFERENCE_DATA (default ../shared/data), CTEST_ARGS.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$here"
what=${1:-test}

packages=(build-essential cmake pkg-config g++ libsimbody-dev coinor-libipopt-dev
  libassimp-dev liblapacke-dev libopenblas-dev libgsl-dev libxml2-dev libjansson-dev
  libplplot-dev plplot-driver-cairo libcmocka-dev zlib1g-dev libmujoco-dev valgrind jq
  libopenmpi-dev openmpi-bin
  libosmesa6-dev libpng-dev chromium)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "tlbf setup: installing ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# the browser viewer's three.js and its test's playwright-core (package-lock.json);
# after this the page and its test work offline
sudo_npm=()
command -v npm >/dev/null || missing_npm=1
if [ -n "${missing_npm:-}" ]; then
  [ "$(id -u)" -eq 0 ] || sudo_npm=(sudo)
  DEBIAN_FRONTEND=noninteractive "${sudo_npm[@]}" apt-get install -y -qq --no-install-recommends nodejs npm
fi
[ -d node_modules/three ] && [ -d node_modules/playwright-core ] || npm ci --no-audit --no-fund

build=${BUILD_DIR:-build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE="${CMAKE_BUILD_TYPE:-RelWithDebInfo}" \
  -DTLBF_WERROR="${TLBF_WERROR:-OFF}" -DTLBF_SANITIZE="${TLBF_SANITIZE:-OFF}" >/dev/null
cmake --build "$build" -j "$(nproc)"

case "$what" in
  build) ;;
  demo) "$build/tlbf" demo --out "${DEMO_OUT:-$build/demo}" ;;
  test) (cd "$build" && ctest --output-on-failure ${CTEST_ARGS:-}) ;;
  *) echo "usage: scripts/run.sh demo|test|build" >&2; exit 2 ;;
esac
