#!/usr/bin/env bash
# Sets up a Debian 12 machine for armcap, builds it, and runs the demo or the test suite.
#
#   deploy/bootstrap.sh demo   install what is missing, build, run the appliance on the
#                              simulated camera and print the accuracy table
#   deploy/bootstrap.sh test   install what is missing, build, run the whole test suite
#
# BUILD_DIR (default: build) chooses the build folder; ARMCAP_JOBS the parallel jobs.
set -euo pipefail

mode=${1:-}
case "$mode" in
  demo|test) ;;
  *) echo "usage: $0 demo|test" >&2; exit 2 ;;
esac

top=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$top/build}
jobs=${ARMCAP_JOBS:-$(nproc)}

# Debian 12 packages armcap builds and tests with (see README "Dependencies").
packages=(
  cmake ninja-build g++ pkg-config ccache
  libopencv-dev libopencv-contrib-dev libopenni2-dev libfreenect-dev
  libeigen3-dev libnlopt-cxx-dev libgpiod-dev libsystemd-dev libsqlite3-dev
  libcpp-httplib-dev nlohmann-json3-dev libtomlplusplus-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  librsvg2-bin poppler-utils
  sqlite3 systemd
  chromium openssl curl          # tests/api: headless dashboard test, TLS certificate, curl
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "bootstrap: installing ${missing[*]}"
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo=sudo
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

cmake -S "$top" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo
cmake --build "$build" -j "$jobs"

case "$mode" in
  test)
    ctest --test-dir "$build" --output-on-failure -j "$jobs"
    ;;
  demo)
    "$top/deploy/demo.sh" "$build"
    ;;
esac
