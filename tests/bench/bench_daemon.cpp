// bench_daemon: armcapd's capture path at 30 fps from the simulator: CPU per frame, frames
// dropped, SQLite time per batch, peak memory. Prints a table; asserts nothing.
//
//   build-x/tests/bench/bench_daemon [SECONDS]     (default 20; the sim runs in real time)
#include <armcap/daemon/camera_factory.h>
#include <armcap/daemon/capture_loop.h>
#include <armcap/daemon/event_loop.h>
#include <armcap/daemon/sample_writer.h>
#include <armcap/daemon/session_processing.h>
#include <armcap/daemon/storage.h>

#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <thread>

using namespace armcap::daemon;

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 20.0;
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("bench-daemon-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string database = (dir / "armcap.db").string();

  CameraSettings camera;
  camera.backend = "sim";
  camera.realtime = true;  // as in the appliance: the sim paces frames at 25-30 Hz
  camera.sim.loop = true;
  const auto scene = makeProtocolScene(camera.sim);

  Storage storage(database);
  const int64_t session = storage.createSession(0, "sim", 0);
  SampleWriterSettings writerSettings;  // the defaults of armcapd.toml
  SampleWriter writer(database, writerSettings);
  CaptureCallbacks callbacks;
  CaptureLoop capture([camera] { return makeCamera(camera); },
                      [scene](const armcap::hal::CameraInfo& info) {
                        return makeTrackingSampler(info, MarkerPipelineSettings{}, scene);
                      },
                      writer, CaptureSettings{}, callbacks);
  capture.start();
  while (!capture.cameraStreaming()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const double start_s = monotonicSeconds();
  capture.beginSession(session);
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  const uint64_t sessionFrames = capture.endSession();
  const double elapsed_s = monotonicSeconds() - start_s;
  writer.flush();
  const CaptureStats cs = capture.stats();
  const SampleWriterStats ws = writer.stats();
  capture.stop();
  const int64_t stored = storage.sampleCount(session);

  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const uint64_t dropped =
      cs.cameraNumberGaps + cs.samplesRefused + (sessionFrames - static_cast<uint64_t>(stored));
  std::printf("bench_daemon: %.1f s of capture from the simulated Kinect (real time)\n", elapsed_s);
  std::printf("  %-34s %10llu\n", "frames in the session",
              static_cast<unsigned long long>(sessionFrames));
  std::printf("  %-34s %10.1f\n", "frame rate [Hz]", sessionFrames / elapsed_s);
  std::printf("  %-34s %10lld\n", "samples stored in SQLite", static_cast<long long>(stored));
  std::printf("  %-34s %10llu\n", "frames dropped (must be 0)",
              static_cast<unsigned long long>(dropped));
  std::printf("  %-34s %10.2f\n", "CPU per frame, tracking+queue [ms]",
              cs.sessionFrames ? 1e3 * cs.cpuTotal_s / cs.sessionFrames : 0.0);
  std::printf("  %-34s %10.2f\n", "wall per frame, mean [ms]",
              cs.sessionFrames ? 1e3 * cs.processTotal_s / cs.sessionFrames : 0.0);
  std::printf("  %-34s %10.2f\n", "wall per frame, max [ms]", 1e3 * cs.processMax_s);
  std::printf("  %-34s %10llu\n", "SQLite batches", static_cast<unsigned long long>(ws.batches));
  std::printf("  %-34s %10.2f\n", "SQLite time per batch, mean [ms]",
              ws.batches ? ws.totalBatch_ms / ws.batches : 0.0);
  std::printf("  %-34s %10.2f\n", "SQLite time per batch, max [ms]", ws.maxBatch_ms);
  std::printf("  %-34s %10zu\n", "writer queue high-water [samples]", ws.maxQueueDepth);
  std::printf("  %-34s %10.1f\n", "peak memory (max RSS) [MB]", usage.ru_maxrss / 1024.0);
  const double processCpu_s = usage.ru_utime.tv_sec + usage.ru_stime.tv_sec +
                              1e-6 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
  std::printf("  %-34s %10.2f\n", "process CPU, all threads [s]", processCpu_s);
  // Includes the simulator's rendering inside read(): a real camera costs far less there.
  std::printf("  %-34s %10.2f\n", "process CPU per frame [ms]",
              sessionFrames ? 1e3 * processCpu_s / sessionFrames : 0.0);
  std::filesystem::remove_all(dir);
  return 0;
}
