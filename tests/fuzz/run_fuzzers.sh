#!/usr/bin/env bash
# Builds the libFuzzer targets (clang++-14, ARMCAP_FUZZ=ON, own build folder) and runs each
# for a bounded time from its committed seed corpus. Any crash, leak, timeout or sanitizer
# report fails the run; the input that caused it is kept for tests/fuzz/corpus/<target>/.
#
#   tests/fuzz/run_fuzzers.sh            build, then fuzz every target
#   tests/fuzz/run_fuzzers.sh trc mot    only these targets
#
# ARMCAP_FUZZ_BUILD_DIR  build folder (default: build-fuzz-clang at the top)
# ARMCAP_FUZZ_SECONDS    fuzzing time per target, seconds (default 40)
# ARMCAP_FUZZ_SEED       libFuzzer's random seed (default 1). Fixed so that CI replays the
#                        same sequence of inputs as the run a developer checked locally for
#                        longer: a CI failure is then a regression of the code, not a new
#                        find by chance. Set it to 0 for a fresh random seed when hunting.
# ARMCAP_FUZZ_PARALLEL   targets fuzzed at once (default: the number of cores, at most 2)
# ARMCAP_FUZZ_OUT        where the working corpora, logs and crash inputs go
#                        (default: BUILD/fuzz-out; the committed corpora are not modified)
# ARMCAP_JOBS            parallel compile jobs
set -euo pipefail

top=$(cd "$(dirname "$0")/../.." && pwd)
build=${ARMCAP_FUZZ_BUILD_DIR:-$top/build-fuzz-clang}
seconds=${ARMCAP_FUZZ_SECONDS:-40}
seed=${ARMCAP_FUZZ_SEED:-1}
cores=$(nproc)
parallel=${ARMCAP_FUZZ_PARALLEL:-$((cores < 2 ? cores : 2))}
jobs=${ARMCAP_JOBS:-$cores}
out=${ARMCAP_FUZZ_OUT:-$build/fuzz-out}
all_targets=(trc vicon_csv angles_csv mot config process_config recording api)

# One target: a fresh working corpus seeded from git, then libFuzzer for $seconds.
fuzz_one() {
  local target=$1 binary="$build/tests/fuzz/fuzz_$1" work="$out/$1"
  rm -rf "$work"
  mkdir -p "$work/corpus" "$work/crashes"
  cp "$top/tests/fuzz/corpus/$target/"* "$work/corpus/"
  local dict=() status=0
  [ -f "$top/tests/fuzz/dict/$target.dict" ] && dict=(-dict="$top/tests/fuzz/dict/$target.dict")
  # -timeout: one input slower than 10 s is a hang; -rss_limit_mb: a parser allocating
  # gigabytes for a small input is a finding too. Leak detection stays on (ASan default).
  # -reload=0: the corpus is not re-read while fuzzing. -use_cmp=0 with a fixed seed:
  # libFuzzer feeds compared values back into its mutations, and some are stack addresses
  # (ASLR), so without it two seed-1 runs of fuzz_trc parted after 27,870 inputs; with it
  # they are identical, also under another environment and folder. A random seed (0) keeps
  # the comparison feedback for hunting. fuzz_api stays a smoke test: the server's threads
  # and timeouts make its runs differ whatever the seed.
  local replay=()
  [ "$seed" != 0 ] && replay=(-use_cmp=0)
  "$binary" "${dict[@]}" "${replay[@]}" -seed="$seed" -reload=0 -max_total_time="$seconds" \
    -timeout=10 -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 \
    -artifact_prefix="$work/crashes/" "$work/corpus" >"$work/log.txt" 2>&1 || status=$?
  local runs cov
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/log.txt" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$work/log.txt" | tail -1 | cut -d' ' -f2)
  if [ "$status" -ne 0 ]; then
    echo "fuzz_$target: FAILED (exit $status) after ${runs:-?} inputs; log $work/log.txt"
    grep -m3 -E 'ERROR: |SUMMARY: |fuzz property violated|terminate called' "$work/log.txt" || true
    ls "$work/crashes/" | sed "s|^|  input: $work/crashes/|"
    return 1
  fi
  echo "fuzz_$target: ${runs:-?} inputs in ${seconds} s, ${cov:-?} coverage edges, no crash"
}

targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=("${all_targets[@]}")

if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$top" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 -DARMCAP_FUZZ=ON >/dev/null
fi
defined=$(ninja -C "$build" -t targets all)
build_targets=()
for t in "${targets[@]}"; do
  if [ "$t" = api ] && ! grep -q '^fuzz_api:' <<<"$defined"; then
    echo "fuzz_api: not built (no daemon_api in this tree yet): skipped"
    continue
  fi
  build_targets+=("fuzz_$t")
done
cmake --build "$build" --target "${build_targets[@]}" -j "$jobs"

export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
export top build seconds seed out
export -f fuzz_one
printf '%s\n' "${build_targets[@]#fuzz_}" |
  xargs -P "$parallel" -I{} bash -c 'fuzz_one "$1"' _ {} |
  tee "$out.summary" || true
if grep -q FAILED "$out.summary"; then
  echo "run_fuzzers: a fuzz target failed; reproduce with: BINARY INPUT (see above)" >&2
  exit 1
fi
echo "run_fuzzers: ${#build_targets[@]} targets, ${seconds} s each (seed $seed), no crash"
