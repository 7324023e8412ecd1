#!/usr/bin/env bash
# Sets up a Debian 12 machine for armcap, builds it, and runs the demo or the test suite.
#
#   deploy/bootstrap.sh demo   install what is missing, build, run the appliance on the
#                              simulated camera and print the accuracy table
#   deploy/bootstrap.sh test   install what is missing, build, run the whole test suite
#                              (below)
#
# BUILD_DIR (default: build) chooses the build folder; ARMCAP_JOBS the parallel jobs.
# Test mode runs the suite once, in its strictest build, then two more stages, each in its
# own folder beside BUILD_DIR:
#   BUILD_DIR-asan   ASan+UBSan build of everything the tests run, the whole CTest suite
#                    (tests/sanitize.sh asan)
#   BUILD_DIR-tsan   TSan build of every threaded test executable       (tests/sanitize.sh tsan)
#   BUILD_DIR-fuzz-clang   libFuzzer targets, ARMCAP_FUZZ_SECONDS (20) each (tests/fuzz/run_fuzzers.sh)
# The plain build (BUILD_DIR, what demo runs) is not built in test mode: on 2 cores a second
# full build and run of the same suite cost about 15 min and find nothing the instrumented
# run does not. ARMCAP_CI_SANITIZERS=0 runs the suite in the plain build instead, without
# the three stages. ARMCAP_SANITIZE_LABELS narrows the ASan run (a ctest label regex, e.g.
# "unit|golden": only what those tests need is built); ARMCAP_FUZZ_SECONDS sets the fuzzers'
# time.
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
  libmicrohttpd-dev libgnutls28-dev libcpp-httplib-dev nlohmann-json3-dev libtomlplusplus-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  librsvg2-bin poppler-utils groff-base   # marker sheet renders; man page check
  clang-14 libclang-rt-14-dev
  sqlite3 systemd
  chromium openssl curl python3  # tests/api, tests/hub: headless dashboard tests (python3 drives the hub's), TLS, curl
  lintian                        # tests/deploy: the Debian package check
  libpq-dev libssl-dev           # armcap-hub: PostgreSQL's client library, certificate pinning
  postgresql-15                  # tests/hub: the server the hub's tests start (as a non-root user)
  libfreenect0.5 libfreenect-bin # tests/freenect: fakenect's libfreenect (replay), its wrapper
  prometheus wireguard-tools     # tests/deploy: the clinic's Prometheus and tunnel configurations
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

# How long each stage took, printed at the end (CI's budget is 30 min on 2 cores).
# Every stage runs even when an earlier one failed (each reports its own findings); the
# script fails when any did.
stage_times=()
failed=0
stage() {
  local name=$1 start=$SECONDS result=ok
  shift
  "$@" || { result=FAILED; failed=1; }
  stage_times+=("$(printf '%-6s %5d s  %s' "$name" $((SECONDS - start)) "$result")")
}
print_stage_times() {
  echo "bootstrap: stage times"
  printf '  %s\n' "${stage_times[@]}"
}

plain_build() {
  cmake -S "$top" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo
  cmake --build "$build" -j "$jobs"
}

case "$mode" in
  test)
    if [ "${ARMCAP_CI_SANITIZERS:-1}" != 0 ]; then
      # ASan+UBSan on every label: the system tests run the instrumented armcap and
      # armcapd (and their children) too. Cold on 2 cores: ~12 min to build, ~8 min to run.
      stage asan env ARMCAP_ASAN_BUILD_DIR="$build-asan" ARMCAP_JOBS="$jobs" \
        "$top/tests/sanitize.sh" asan
      stage tsan env ARMCAP_TSAN_BUILD_DIR="$build-tsan" ARMCAP_JOBS="$jobs" \
        "$top/tests/sanitize.sh" tsan
      stage fuzz env ARMCAP_FUZZ_BUILD_DIR="$build-fuzz-clang" ARMCAP_JOBS="$jobs" \
        ARMCAP_FUZZ_SECONDS="${ARMCAP_FUZZ_SECONDS:-20}" "$top/tests/fuzz/run_fuzzers.sh"
    else
      stage build plain_build
      stage ctest ctest --test-dir "$build" --output-on-failure -j "$jobs"
    fi
    print_stage_times
    exit $failed
    ;;
  demo)
    plain_build
    "$top/deploy/demo.sh" "$build"
    ;;
esac
