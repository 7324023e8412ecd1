// bench_replay: frames per second of writing (the recorder's cost) and replaying (read +
// decode) a 640x480 recording, generated here with RecordingWriter. Prints a table.
//
//   cmake --build build --target bench_replay && build/tests/bench/bench_replay [frames]
#include <armcap/hal/camera_replay.h>
#include <armcap/hal/recording.h>

#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

namespace {

using namespace armcap::hal;

// A Kinect-like scene: smooth colour gradients with sensor noise, and depth of a slanted
// wall (1.5-3 m, mm units) with holes, so that PNG compression works as on real frames.
Frame makeFrame(int i, std::mt19937& rng) {
  Frame f;
  f.width = 640;
  f.height = 480;
  f.depthFactor = 1000;
  f.deviceTime_s = 1000.0 + i / 30.0;
  f.colorBgr.resize(640 * 480 * 3);
  f.depth.resize(640 * 480);
  std::normal_distribution<double> noise(0, 3);
  for (int y = 0; y < 480; ++y) {
    for (int x = 0; x < 640; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * 640 + x;
      const double shade = 90 + 60 * std::sin((x + 3 * i) * 0.01) + 40 * std::cos(y * 0.013);
      for (int c = 0; c < 3; ++c)
        f.colorBgr[3 * p + c] =
            static_cast<uint8_t>(std::clamp(shade + 20 * c + noise(rng), 0.0, 255.0));
      const bool hole = ((x / 40 + y / 30 + i) % 17) == 0;
      f.depth[p] = hole ? 0 : static_cast<uint16_t>(1500 + 2.3 * x + 0.4 * y + noise(rng));
    }
  }
  return f;
}

double now_s() { return monotonicNow_s(); }

// CPU time of this thread: the machine is shared, so wall time alone says little.
double cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::max(10, std::atoi(argv[1])) : 90;
  const std::filesystem::path root =
      std::filesystem::temp_directory_path() / ("armcap-bench-replay-" + std::to_string(getpid()));
  std::mt19937 rng(1);
  std::vector<Frame> source;
  for (int i = 0; i < 10; ++i) source.push_back(makeFrame(i, rng));  // reused cyclically

  CameraInfo camera;
  camera.intrinsics = {640, 480, 525, 525, 319.5, 239.5};
  camera.depthFactor = 1000;

  std::printf("bench_replay: %d frames of 640x480 colour + 16-bit depth, one thread\n", frames);
  std::printf("(CPU ms is this thread's CPU time; wall time depends on the machine's load)\n\n");
  std::printf("%-40s %10s %10s %10s %10s\n", "stage", "CPU ms/fr", "wall ms/fr", "CPU fps",
              "MB/frame");
  std::string replayDir;
  for (int level : {-1, 1, 3}) {
    const std::string dir = (root / ("level" + std::to_string(level + 1))).string();
    RecordingWriter writer;
    RecordingWriterOptions options;
    options.pngCompression = level;
    if (Status s = writer.open(dir, camera, options); !s) {
      std::fprintf(stderr, "error: %s\n", s.message().c_str());
      return 1;
    }
    const double wall0 = now_s(), cpu0 = cpu_s();
    for (int i = 0; i < frames; ++i) {
      Frame f = source[i % source.size()];
      f.deviceTime_s = 1000.0 + i / 30.0;
      if (Status s = writer.write(f); !s) {
        std::fprintf(stderr, "error: %s\n", s.message().c_str());
        return 1;
      }
    }
    writer.close();
    const double cpu = (cpu_s() - cpu0) / frames, wall = (now_s() - wall0) / frames;
    std::uintmax_t bytes = 0;
    for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
      if (e.is_regular_file()) bytes += e.file_size();
    char label[64];
    if (level < 0)
      std::snprintf(label, sizeof label, "write (recorder), default fast PNG");
    else
      std::snprintf(label, sizeof label, "write (recorder), PNG level %d", level);
    std::printf("%-40s %10.2f %10.2f %10.1f %10.3f\n", label, 1000 * cpu, 1000 * wall, 1 / cpu,
                bytes / 1e6 / frames);
    if (level < 0) replayDir = dir;
  }

  // Replay as fast as possible the recording the recorder writes by default.
  std::vector<double> cpuPasses, wallPasses;
  for (int pass = 0; pass < 3; ++pass) {
    CameraReplay replay({replayDir});
    if (Status s = replay.open(); !s) {
      std::fprintf(stderr, "error: %s\n", s.message().c_str());
      return 1;
    }
    replay.start();
    Frame frame;
    int read = 0;
    const double wall0 = now_s(), cpu0 = cpu_s();
    while (replay.read(frame, 0) == ReadStatus::Frame) ++read;
    cpuPasses.push_back((cpu_s() - cpu0) / read);
    wallPasses.push_back((now_s() - wall0) / read);
    if (read != frames) {
      std::fprintf(stderr, "error: replayed %d of %d frames: %s\n", read, frames,
                   replay.lastError().message().c_str());
      return 1;
    }
  }
  const double cpu = median(cpuPasses), wall = median(wallPasses);
  std::printf("%-40s %10.2f %10.2f %10.1f %10s\n", "replay (read + decode), median of 3",
              1000 * cpu, 1000 * wall, 1 / cpu, "-");

  // Opening alone: index files, camera.json, a stat() per listed file, pairing.
  const double wall0 = now_s(), cpu0 = cpu_s();
  CameraReplay replay({replayDir});
  replay.open();
  std::printf("%-40s %10.2f %10.2f %10s %10s\n", "open() of the whole recording (ms total)",
              1000 * (cpu_s() - cpu0), 1000 * (now_s() - wall0), "-", "-");
  std::filesystem::remove_all(root);
  return 0;
}
