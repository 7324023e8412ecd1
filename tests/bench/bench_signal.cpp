// Benchmark of the signal chain and the marker/angle file formats: prints a table of
// milliseconds per call (median of repeats) for session lengths the appliance sees.
#include <armcap/algo/signal.h>
#include <armcap/daemon/formats.h>

#include <malloc.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

namespace {

using armcap::algo::Vec3;

double medianMs(const std::function<void()>& work, int repeats) {
  std::vector<double> ms;
  for (int r = 0; r < repeats; ++r) {
    const auto start = std::chrono::steady_clock::now();
    work();
    const auto end = std::chrono::steady_clock::now();
    ms.push_back(std::chrono::duration<double, std::milli>(end - start).count());
  }
  std::nth_element(ms.begin(), ms.begin() + ms.size() / 2, ms.end());
  return ms[ms.size() / 2];
}

/// Kinect-like session: ~27 Hz with jitter, 3 markers, 1% missing frames in short bursts
/// and one 2 s occlusion of the elbow.
struct Session {
  std::vector<double> times_s;
  std::vector<std::vector<Vec3>> markers{3};
};

Session makeSession(double duration_s) {
  Session s;
  double t = 1000.0;
  for (int i = 0; t < 1000.0 + duration_s; ++i) {
    s.times_s.push_back(t);
    const double phase = 2.0 * 3.14159265358979 * 0.4 * (t - 1000.0);
    for (int m = 0; m < 3; ++m) {
      const bool missing = (i % 211) < 2 || (m == 1 && i > 300 && i < 354);
      s.markers[m].push_back(missing ? armcap::algo::kMissingVec3
                                     : Vec3{0.2 * m * std::sin(phase), -0.3 * m, 1.5 + 0.01 * m});
    }
    t += 1.0 / 27.0 + 0.004 * std::sin(0.7 * i);
  }
  return s;
}

}  // namespace

int main() {
  // Two passes: glibc hands blocks > 128 KB back to the kernel on free, so each call of a
  // long session first-touches fresh pages (expensive on this VM); the second pass keeps
  // freed memory in the heap and shows the computation alone.
  for (const bool warmHeap : {false, true}) {
    if (warmHeap) {
      mallopt(M_MMAP_THRESHOLD, 512 << 20);
      mallopt(M_TRIM_THRESHOLD, 512 << 20);
    }
    std::printf(
        "signal chain (resample 30 Hz + gap fill + 2nd-order 6 Hz filtfilt), 3 markers, %s\n",
        warmHeap ? "memory kept in the heap" : "default malloc");
    std::printf("%-12s %10s %12s %12s\n", "session", "frames", "chain [ms]", "us/frame");
    for (double duration_s : {10.0, 60.0, 600.0, 3600.0}) {
      const Session s = makeSession(duration_s);
      const int repeats = duration_s > 1000 ? 3 : 11;
      const double ms =
          medianMs([&] { armcap::algo::conditionMarkers(s.times_s, s.markers); }, repeats);
      std::printf("%-12s %10zu %12.3f %12.3f\n", (std::to_string(int(duration_s)) + " s").c_str(),
                  s.times_s.size(), ms, 1000.0 * ms / s.times_s.size());
    }
    std::printf("\n");
  }

  std::printf("filtfilt alone, one axis, 600 s at 30 Hz (18000 samples)\n");
  std::printf("%-8s %10s\n", "order", "ms");
  for (int order : {2, 4, 8}) {
    const auto f = armcap::algo::designButterworthLowPass(order, 6.0, 30.0);
    std::vector<double> x(18000);
    for (std::size_t i = 0; i < x.size(); ++i) x[i] = std::sin(0.01 * i) + 0.01 * std::sin(3.0 * i);
    const double ms = medianMs(
        [&] {
          std::vector<double> y = x;
          armcap::algo::filtfilt(f, y);
        },
        11);
    std::printf("%-8d %10.3f\n", order, ms);
  }

  std::printf("\nfile formats (real data in tests/data and a 600 s session written here)\n");
  std::printf("%-44s %10s\n", "operation", "ms");
  const std::string data = ARMCAP_TEST_DATA_DIR "/pyomeca-upperlimb-vicon/";
  std::printf("%-44s %10.3f\n", "readViconCsv markers.csv (580 x 51 markers)",
              medianMs([&] { armcap::daemon::readViconCsv(data + "markers.csv"); }, 5));
  std::printf("%-44s %10.3f\n", "readTrc markers.trc (93 x 51 markers)",
              medianMs([&] { armcap::daemon::readTrc(data + "markers.trc"); }, 5));
  const Session s = makeSession(600.0);
  armcap::daemon::MarkerTable table;
  table.dataRate_Hz = 30.0;
  table.names = {"shoulder", "elbow", "hand"};
  table.time_s = s.times_s;
  table.positions_m = s.markers;
  const std::string trc = "/tmp/bench_signal_markers.trc";
  std::printf("%-44s %10.3f\n", "writeTrc 600 s, 3 markers",
              medianMs([&] { armcap::daemon::writeTrc(trc, table); }, 5));
  std::printf("%-44s %10.3f\n", "readTrc 600 s, 3 markers",
              medianMs([&] { armcap::daemon::readTrc(trc); }, 5));
  std::remove(trc.c_str());
  return 0;
}
