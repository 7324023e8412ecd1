#!/usr/bin/env bash
# Sanitizer builds of the test suite, each in its own build folder beside the main build.
#
#   tests/sanitize.sh asan   g++ with ASan + UBSan (ARMCAP_SANITIZE=ON): whole build, then
#                            ctest on the labels in ARMCAP_SANITIZE_LABELS (unit|golden)
#   tests/sanitize.sh tsan   g++ with TSan (ARMCAP_TSAN=ON): only the threaded daemon tests
#                            (event loop, batching writer, job thread, session machine, API)
#
# ARMCAP_ASAN_BUILD_DIR / ARMCAP_TSAN_BUILD_DIR   build folders (default build-asan, build-tsan)
# ARMCAP_SANITIZE_LABELS   ctest label regex for asan (default "unit|golden"; "" = all)
# ARMCAP_JOBS              parallel compile and test jobs
# Any sanitizer report stops the test that made it (halt_on_error, -fno-sanitize-recover),
# so the run fails; the report is in ctest's output.
set -euo pipefail

mode=${1:-}
top=$(cd "$(dirname "$0")/.." && pwd)
jobs=${ARMCAP_JOBS:-$(nproc)}

# Test executables with threads of their own, for TSan (names of tests/*/CMakeLists.txt).
# Only the ones verified clean so far run by default; ARMCAP_TSAN_ALL=1 adds the rest
# (daemon_core_test, test_hal_replay, test_hal_recorder, api_unit_test), not yet checked.
tsan_tests=(daemon_system_test daemon_storage_test daemon_jobs_test)
if [ "${ARMCAP_TSAN_ALL:-0}" = 1 ]; then
  tsan_tests+=(daemon_core_test test_hal_replay test_hal_recorder api_unit_test)
fi

case "$mode" in
  asan)
    build=${ARMCAP_ASAN_BUILD_DIR:-$top/build-asan}
    labels=${ARMCAP_SANITIZE_LABELS-unit|golden}
    # -O1: an instrumented heavy file (OpenCV, Eigen, json) took ~35 s of CPU at -O2 with g++;
    # -O1 keeps the IK tests fast enough and the build inside the CI budget.
    cmake -S "$top" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DARMCAP_SANITIZE=ON \
      -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g -DNDEBUG"
    cmake --build "$build" -j "$jobs"
    export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1:strict_string_checks=1}
    export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
    label_args=()
    [ -z "$labels" ] || label_args=(-L "$labels")
    ctest --test-dir "$build" --output-on-failure -j "$jobs" "${label_args[@]}"
    ;;
  tsan)
    build=${ARMCAP_TSAN_BUILD_DIR:-$top/build-tsan}
    cmake -S "$top" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DARMCAP_TSAN=ON \
      -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g -DNDEBUG"
    # Only the executables this tree defines (a listing, not grep -q on a pipe: pipefail).
    defined=$(ninja -C "$build" -t targets all)
    present=()
    for t in "${tsan_tests[@]}"; do
      grep -q "^$t:" <<<"$defined" && present+=("$t")
    done
    cmake --build "$build" -j "$jobs" --target "${present[@]}"
    # second_deadlock_stack: both stacks of a lock-order inversion; halt: one report fails.
    export TSAN_OPTIONS=${TSAN_OPTIONS:-halt_on_error=1:second_deadlock_stack=1}
    status=0
    for t in "${present[@]}"; do
      binary=$(find "$build/tests" -type f -name "$t" -perm -u+x | head -1)
      echo "tsan: $t"
      "$binary" --gtest_brief=1 || { echo "tsan: $t FAILED" >&2; status=1; }
    done
    exit $status
    ;;
  *)
    echo "usage: $0 asan|tsan" >&2
    exit 2
    ;;
esac
