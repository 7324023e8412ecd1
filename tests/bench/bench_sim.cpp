// bench_sim: frames per second of the simulated Kinect, render only and render + PNG write.
//
// Usage: bench_sim [--frames N] [--dump DIR]   (DIR receives a few frames as PNGs to look at)
// Prints a table: wall and CPU ms per frame (median, 90th percentile) and frames per second
// of CPU time on one core (the honest number on a shared machine).
#include <armcap/daemon/camera_factory.h>
#include <armcap/hal/camera_sim.h>
#include <armcap/hal/recording.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <time.h>

namespace {

double nowMs() {
  using namespace std::chrono;
  return duration<double, std::milli>(steady_clock::now().time_since_epoch()).count();
}

// CPU time of this thread: on a shared 2-core machine wall time measures the neighbours.
double cpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

void report(const char* label, std::vector<double> ms, std::vector<double> cpu) {
  std::sort(ms.begin(), ms.end());
  std::sort(cpu.begin(), cpu.end());
  const double median = ms[ms.size() / 2], p90 = ms[ms.size() * 9 / 10];
  double total = 0;
  for (double v : cpu) total += v;
  std::printf("%-34s %8.2f %8.2f %8.2f %8.2f %8.1f\n", label, median, p90, cpu[cpu.size() / 2],
              cpu[cpu.size() * 9 / 10], 1000.0 * cpu.size() / total);
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 150;
  std::string dump;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--frames") && i + 1 < argc)
      frames = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--dump") && i + 1 < argc)
      dump = argv[++i];
  }
  frames = std::max(frames, 10);
  armcap::daemon::SimCameraSettings settings;
  const auto scene = armcap::daemon::makeProtocolScene(settings);
  std::printf("bench_sim: subject 1 protocol (%.1f s), 640x480, %d frames per row, one thread\n",
              scene->duration_s(), frames);
  std::printf("%-34s %8s %8s %8s %8s %8s\n", "case", "wall p50", "wall p90", "cpu p50", "cpu p90",
              "fps(cpu)");

  for (const bool ideal : {true, false}) {
    const armcap::hal::SimEffects effects =
        ideal ? armcap::hal::SimEffects::ideal() : armcap::hal::SimEffects{};
    armcap::hal::SimRenderer renderer(armcap::hal::Intrinsics{}, effects, 1);
    armcap::hal::Frame frame;
    std::vector<double> ms, cpu;
    for (int k = 0; k < frames; ++k) {
      // Consecutive 30 Hz frames from 10 s on (mid-protocol, the arm moving), as recorded.
      const double t_s = 10.0 + k / 30.0;
      const double t0 = nowMs(), c0 = cpuMs();
      renderer.render(*scene, k, t_s, frame);
      ms.push_back(nowMs() - t0);
      cpu.push_back(cpuMs() - c0);
      if (!dump.empty() && !ideal && k % (frames / 10) == 0) {
        std::filesystem::create_directories(dump);
        cv::Mat bgr(frame.height, frame.width, CV_8UC3, frame.colorBgr.data());
        cv::Mat depth(frame.height, frame.width, CV_16UC1, frame.depth.data());
        cv::imwrite(dump + "/rgb_" + std::to_string(k) + ".png", bgr);
        cv::Mat depthView;
        depth.convertTo(depthView, CV_8U, 255.0 / 3000.0);
        cv::imwrite(dump + "/depth_" + std::to_string(k) + ".png", depthView);
      }
    }
    report(ideal ? "render, ideal (no effects)" : "render, all Kinect effects", ms, cpu);
  }

  // Render + write through the recording writer (PNG level 1), as `armcap simulate` does.
  const std::string dir = (std::filesystem::temp_directory_path() / "armcap_bench_sim").string();
  std::filesystem::remove_all(dir);
  armcap::hal::CameraSimSettings cameraSettings;
  cameraSettings.scene = scene;
  armcap::hal::CameraSim camera(cameraSettings);
  if (!camera.open() || !camera.start()) {
    std::fprintf(stderr, "bench_sim: cannot open the simulated camera\n");
    return 1;
  }
  armcap::hal::RecordingWriter writer;
  if (armcap::hal::Status s = writer.open(dir, camera.info()); !s) {
    std::fprintf(stderr, "bench_sim: %s\n", s.message().c_str());
    return 1;
  }
  std::vector<double> ms, cpu;
  armcap::hal::Frame frame;
  for (int k = 0; k < frames; ++k) {
    const double t0 = nowMs(), c0 = cpuMs();
    if (camera.read(frame, 1000) != armcap::hal::ReadStatus::Frame) break;
    if (!writer.write(frame)) break;
    ms.push_back(nowMs() - t0);
    cpu.push_back(cpuMs() - c0);
  }
  writer.close();
  report("render + PNG write (CameraSim)", ms, cpu);
  std::filesystem::remove_all(dir);
  return 0;
}
