// Benchmark of the constrained IK (algo_ik): time and memory on 10 s, 60 s and 600 s sessions.
//
// Input: the smooth synthetic motion of tests/ik at 30 Hz with 4 mm Gaussian noise per axis,
// (a) low-passed like the trajectory stage does (2nd order 6 Hz zero-phase Butterworth), which
// is what the IK sees in armcap, and (b) unfiltered, the worst case for the velocity limit.
// Single thread; wall and CPU time (the machine is shared: CPU time is the fair number). Run: cmake
// --build build --target bench_ik && build/tests/bench/bench_ik
#include "../ik/ik_synthetic.h"

#include <armcap/algo/signal.h>

#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>

namespace {

double maxRss_MB() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;  // kilobytes on Linux
}

void run(double duration_s, bool filtered) {
  using namespace armcap;
  auto trial = testing::makeTrial(testing::smoothMotion, duration_s, 30.0, 0.004, 11);
  if (filtered) {
    algo::lowPassZeroPhase(trial.input.shoulder_m, 30.0);
    algo::lowPassZeroPhase(trial.input.elbow_m, 30.0);
    algo::lowPassZeroPhase(trial.input.hand_m, 30.0);
  }
  const auto start = std::chrono::steady_clock::now();
  const std::clock_t cpuStart = std::clock();
  const algo::IkResult r = algo::solveIk(trial.input, algo::IkSettings{});
  const double cpu_s = static_cast<double>(std::clock() - cpuStart) / CLOCKS_PER_SEC;
  const double elapsed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const auto rms = testing::rmsErrorDeg(r, trial.truth_rad, [](std::size_t) { return true; });
  std::size_t windowSamples = 0;
  for (const auto& w : r.report.windows) windowSamples += w.count;
  std::printf(
      "%8.0f %9s %8zu %9.3f %9.3f %9.1f %6d %8zu %8zu %8zu %10zu %8.1f   %.2f %.2f %.2f %.2f\n",
      duration_s, filtered ? "6Hz" : "raw", r.samples.size(), elapsed_s, cpu_s,
      1e6 * cpu_s / r.samples.size(), r.report.sweeps, r.report.perSampleSolves,
      r.report.windows.size(), r.report.windowVariables, windowSamples, maxRss_MB(), rms[0], rms[1],
      rms[2], rms[3]);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
  std::printf("IK on 30 Hz trajectories, 4 mm noise, one thread (solveIk, default settings)\n");
  std::printf("%8s %9s %8s %9s %9s %9s %6s %8s %8s %8s %10s %8s   %s\n", "dur_s", "input",
              "samples", "wall_s", "cpu_s", "cpu_us/smp", "sweeps", "1-sample", "windows",
              "vars/win", "win_samples", "maxRSS_MB", "RMS deg (th1..th4)");
  for (double d : {10.0, 60.0, 600.0}) {
    if (quick && d > 60) break;
    run(d, true);
    run(d, false);
  }
  return 0;
}
