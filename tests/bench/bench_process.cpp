// bench_process: throughput of `armcap process` on a 640x480 recording, time per stage.
//
//   bench_process RECORDING_DIR [--repeat N] [--sampling plane|median|paper]
// e.g. after `armcap simulate --out /tmp/rec --subject 1 --trial 1`. Prints wall and process
// CPU seconds (the machine may be shared: CPU time is the steadier number), frames per
// second, and milliseconds per frame for each stage of processRecording.
#include <armcap/daemon/process_pipeline.h>

#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <string>

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_process RECORDING_DIR [--repeat N] [--sampling NAME]\n");
    return 2;
  }
  const std::string recording = argv[1];
  int repeat = 1;
  armcap::daemon::ProcessSettings settings;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string arg = argv[i];
    if (arg == "--repeat") repeat = std::atoi(argv[i + 1]);
    if (arg == "--sampling")
      settings.markers.depth.sampling = armcap::algo::depthSamplingFromString(argv[i + 1]);
  }
  const std::string out =
      (std::filesystem::temp_directory_path() / "armcap-bench-process").string();
  std::printf("%-6s %7s %7s %8s | %8s %8s %8s %8s %8s  [ms per frame, wall]\n", "run", "frames",
              "wall s", "CPU s", "decode", "tracking", "depth", "traj.", "write");
  for (int r = 0; r < repeat; ++r) {
    const std::clock_t cpuStart = std::clock();
    armcap::daemon::ProcessResult result;
    try {
      result = armcap::daemon::processRecording(recording, out, settings);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "bench_process: %s\n", e.what());
      return 1;
    }
    const double cpu_s = double(std::clock() - cpuStart) / CLOCKS_PER_SEC;
    const armcap::daemon::ProcessTimings& t = result.timings;
    const double n = result.markers.frames > 0 ? double(result.markers.frames) : 1.0;
    std::printf("%-6d %7zu %7.2f %8.2f | %8.3f %8.3f %8.3f %8.3f %8.3f\n", r + 1,
                result.markers.frames, t.total_s, cpu_s, 1e3 * t.decode_s / n,
                1e3 * t.tracking_s / n, 1e3 * t.lifting_s / n, 1e3 * t.trajectory_s / n,
                1e3 * t.write_s / n);
    std::printf("       %.1f frames/s wall, %.1f frames/s of CPU; recording rate %.1f Hz\n",
                n / t.total_s, n / cpu_s, result.markers.measuredRate_Hz());
  }
  return 0;
}
