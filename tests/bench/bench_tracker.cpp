// bench_tracker: per-frame cost and accuracy of the marker tracker against plain whole-frame
// detectMarkers on every frame, one thread, 640x480.
//
//   bench_tracker [RECORDING_DIR] [--frames N]
// Without a recording: 300 synthetic frames (tests/vision/synthetic_scene.h; known corners,
// so centre errors are printed too). With one (e.g. from `armcap simulate`): its colour
// frames, rates only.
#include "synthetic_scene.h"

#include <armcap/algo/tracker.h>

#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

using namespace armcap;

namespace {

struct Video {
  std::vector<cv::Mat> frames;
  std::vector<std::array<algo::MarkerQuad, 3>> truth;  // empty for recordings
};

Video syntheticVideo(int count) {
  Video v;
  test::SyntheticScene scene(algo::MarkerSet{}, test::SceneParams{});
  for (int f = 0; f < count; ++f) {
    std::array<test::MarkerPose2D, 3> poses;
    for (int i = 0; i < 3; ++i) poses[i] = test::SyntheticScene::pathPose(i, f, 8.0, 0.96);
    cv::Mat bgr;
    std::array<algo::MarkerQuad, 3> truth;
    scene.render(poses, bgr, truth);
    v.frames.push_back(bgr);
    v.truth.push_back(truth);
  }
  return v;
}

Video recordingVideo(const std::string& dir, int count) {
  Video v;
  std::ifstream index(dir + "/rgb.txt");
  std::string line;
  while (std::getline(index, line) && static_cast<int>(v.frames.size()) < count) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    double t;
    std::string path;
    fields >> t >> path;
    cv::Mat bgr = cv::imread(dir + "/" + path, cv::IMREAD_COLOR);
    if (bgr.empty()) {
      std::fprintf(stderr, "cannot read %s/%s\n", dir.c_str(), path.c_str());
      std::exit(1);
    }
    v.frames.push_back(bgr);
  }
  if (v.frames.empty()) {
    std::fprintf(stderr, "no frames in %s/rgb.txt\n", dir.c_str());
    std::exit(1);
  }
  return v;
}

algo::ImageView viewOf(const cv::Mat& m) {
  return {m.cols, m.rows, static_cast<int>(m.step), m.data};
}

struct Timing {
  double median_ms, p90_ms, mean_ms, max_ms;
};

Timing summarize(std::vector<double> ms) {
  std::sort(ms.begin(), ms.end());
  double sum = 0;
  for (double x : ms) sum += x;
  return {ms[ms.size() / 2], ms[ms.size() * 9 / 10], sum / ms.size(), ms.back()};
}

// Thread CPU time: on a shared 2-core machine wall time mostly measures the neighbours.
double cpuNow_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * ts.tv_sec + 1e-6 * ts.tv_nsec;
}

void runTracker(const char* name, const algo::TrackerParams& params, const Video& v) {
  algo::MarkerTracker tracker(params);
  std::vector<double> ms, error;
  std::array<int, 3> detected{}, tracked{}, lost{};
  long fullFrame = 0, roi = 0;
  for (size_t f = 0; f < v.frames.size(); ++f) {
    const double start = cpuNow_ms();
    const algo::TrackerOutput out = tracker.process(viewOf(v.frames[f]));
    ms.push_back(cpuNow_ms() - start);
    fullFrame += out.stats.fullFrameDetections;
    roi += out.stats.roiDetections;
    for (int i = 0; i < 3; ++i) {
      const algo::MarkerObservation& m = out.markers[i];
      detected[i] += m.state == algo::MarkerState::Detected;
      tracked[i] += m.state == algo::MarkerState::Tracked;
      lost[i] += m.state == algo::MarkerState::Lost;
      if (m.state != algo::MarkerState::Lost && !v.truth.empty()) {
        const algo::Pixel c = algo::quadCentre(v.truth[f][i]);
        error.push_back(std::hypot(m.centre.u - c.u, m.centre.v - c.v));
      }
    }
  }
  const Timing t = summarize(ms);
  const double n = v.frames.size();
  std::printf("%-34s %7.3f %7.3f %7.3f %7.2f |", name, t.median_ms, t.p90_ms, t.mean_ms, t.max_ms);
  for (int i = 0; i < 3; ++i)
    std::printf(" %4.2f/%4.2f/%4.2f", detected[i] / n, tracked[i] / n, lost[i] / n);
  std::printf(" | full %4.2f roi %4.2f", fullFrame / n, roi / n);
  if (!error.empty()) {
    std::sort(error.begin(), error.end());
    std::printf(" | err med %.3f p95 %.3f px", error[error.size() / 2],
                error[error.size() * 95 / 100]);
  }
  std::printf("\n");
}

void runFullFrame(const char* name, const algo::DetectorParams& params, const Video& v) {
  const algo::MarkerDetector detector(algo::MarkerDictionary{}, params);
  std::vector<double> ms;
  std::array<int, 3> found{};
  for (const cv::Mat& frame : v.frames) {
    const double start = cpuNow_ms();
    const std::vector<algo::MarkerDetection> d = detector.detect(viewOf(frame));
    ms.push_back(cpuNow_ms() - start);
    for (int i = 0; i < 3; ++i)
      found[i] += std::any_of(d.begin(), d.end(), [i](const auto& x) { return x.id == i; });
  }
  const Timing t = summarize(ms);
  const double n = v.frames.size();
  std::printf("%-34s %7.3f %7.3f %7.3f %7.2f |", name, t.median_ms, t.p90_ms, t.mean_ms, t.max_ms);
  for (int i = 0; i < 3; ++i) std::printf(" found %4.2f     ", found[i] / n);
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);  // one core, as the appliance budget says
  std::string recording;
  int count = 300;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--frames" && i + 1 < argc)
      count = std::atoi(argv[++i]);
    else
      recording = arg;
  }
  const Video v = recording.empty() ? syntheticVideo(count) : recordingVideo(recording, count);
  std::printf("%zu frames %dx%d (%s), one thread\n\n", v.frames.size(), v.frames[0].cols,
              v.frames[0].rows,
              recording.empty() ? "synthetic, 15-22 px markers" : recording.c_str());
  std::printf("%-34s %7s %7s %7s %7s | %-14s %-14s %-14s\n", "CPU per frame [ms]", "median", "p90",
              "mean", "max", "shoulder d/t/l", "elbow d/t/l", "hand d/t/l");
  runFullFrame("detectMarkers, OpenCV defaults", algo::opencvDefaultDetectorParams(), v);
  runFullFrame("detectMarkers, tuned", algo::DetectorParams{}, v);
  for (int reanchor : {1, 3, 5, 10}) {
    algo::TrackerParams p;
    p.reanchorEvery_frames = reanchor;
    char name[64];
    std::snprintf(name, sizeof name, "tracker, re-anchor every %d", reanchor);
    runTracker(name, p, v);
  }
  for (int upsample : {1, 3}) {
    algo::TrackerParams p;
    p.roiUpsample = upsample;
    char name[64];
    std::snprintf(name, sizeof name, "tracker, ROI upsample x%d", upsample);
    runTracker(name, p, v);
  }
  return 0;
}
