// bench_replay: frames per second of writing (the recorder's cost) and replaying (read +
// decode) a 640x480 recording, generated here with RecordingWriter. Prints a table.
//
//   cmake --build build --target bench_replay && build/tests/bench/bench_replay [frames]
#include <armcap/hal/camera_replay.h>
#include <armcap/hal/recording.h>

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

  std::printf("bench_replay: %d frames of 640x480 colour + 16-bit depth, one thread\n\n", frames);
  std::printf("%-34s %10s %12s %12s\n", "stage", "frames/s", "ms/frame", "MB/frame");
  std::string replayDir;
  for (int level : {1, 3, 6}) {
    const std::string dir = (root / ("level" + std::to_string(level))).string();
    RecordingWriter writer;
    RecordingWriterOptions options;
    options.pngCompression = level;
    if (Status s = writer.open(dir, camera, options); !s) {
      std::fprintf(stderr, "error: %s\n", s.message().c_str());
      return 1;
    }
    const double start = now_s();
    for (int i = 0; i < frames; ++i) {
      Frame f = source[i % source.size()];
      f.deviceTime_s = 1000.0 + i / 30.0;
      if (Status s = writer.write(f); !s) {
        std::fprintf(stderr, "error: %s\n", s.message().c_str());
        return 1;
      }
    }
    writer.close();
    const double elapsed = now_s() - start;
    std::uintmax_t bytes = 0;
    for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
      if (e.is_regular_file()) bytes += e.file_size();
    char label[64];
    std::snprintf(label, sizeof label, "write (recorder), png level %d", level);
    std::printf("%-34s %10.1f %12.2f %12.3f\n", label, frames / elapsed, 1000 * elapsed / frames,
                bytes / 1e6 / frames);
    if (level == 1) replayDir = dir;
  }

  // Replay as fast as possible, the level-1 recording (what the recorder writes by default).
  std::vector<double> passes;
  for (int pass = 0; pass < 3; ++pass) {
    CameraReplay replay({replayDir});
    if (Status s = replay.open(); !s) {
      std::fprintf(stderr, "error: %s\n", s.message().c_str());
      return 1;
    }
    replay.start();
    Frame frame;
    int read = 0;
    const double start = now_s();
    while (replay.read(frame, 0) == ReadStatus::Frame) ++read;
    passes.push_back((now_s() - start) / read);
    if (read != frames) {
      std::fprintf(stderr, "error: replayed %d of %d frames: %s\n", read, frames,
                   replay.lastError().message().c_str());
      return 1;
    }
  }
  const double perFrame_s = median(passes);
  std::printf("%-34s %10.1f %12.2f %12s\n", "replay (read + decode), median of 3", 1 / perFrame_s,
              1000 * perFrame_s, "-");

  // Opening alone: index files, camera.json, a stat() per listed file, pairing.
  const double openStart = now_s();
  CameraReplay replay({replayDir});
  replay.open();
  std::printf("%-34s %10s %12.2f %12s\n", "open() of the recording", "-",
              1000 * (now_s() - openStart), "(ms total)");
  std::filesystem::remove_all(root);
  return 0;
}
