// MarkerPipeline: hal::Frame -> algo views (no copy) -> tracker -> depth lifting -> body frame.
#include <armcap/daemon/marker_pipeline.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace armcap::daemon {

namespace {
double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}
}  // namespace

const char* frameFaultName(FrameFault fault) {
  switch (fault) {
    case FrameFault::None:
      return "usable";
    case FrameFault::WrongSize:
      return "size differs from the camera's intrinsics";
    case FrameFault::GarbageDepth:
      return "depth is noise";
  }
  return "?";
}

namespace {

std::string sizeText(int width, int height) {
  return std::to_string(width) + "x" + std::to_string(height);
}

// The noise test of checkFrame() on a depth image of the right size: the fraction of
// implausible pixels, 0 when too few are measured to judge.
double depthNoiseFraction(const hal::Frame& frame, const algo::DepthLiftParams& params) {
  constexpr int kStep = 4;                   // every 4th pixel of every 4th row
  constexpr std::size_t kMinMeasured = 100;  // fewer: too little depth to judge, not noise
  const double factor = frame.depthFactor > 0 ? frame.depthFactor : 1000;
  const double minUnits = params.minDepth_m * factor;
  const double maxUnits = params.maxDepth_m * factor;
  std::size_t measured = 0, implausible = 0;
  for (int v = 0; v < frame.height; v += kStep) {
    const uint16_t* row = frame.depth.data() + static_cast<std::size_t>(v) * frame.width;
    for (int u = 0; u + 1 < frame.width; u += kStep) {
      const double d = row[u];
      if (d == 0) continue;
      ++measured;
      const double right = row[u + 1];
      if (d < minUnits || d > maxUnits || (right != 0 && std::abs(right - d) > 0.1 * d))
        ++implausible;
    }
  }
  return measured >= kMinMeasured ? static_cast<double>(implausible) / measured : 0.0;
}

}  // namespace

FrameCheck checkFrame(const hal::Frame& frame, const hal::Intrinsics& intrinsics,
                      const algo::DepthLiftParams& depth) {
  FrameCheck check;
  const std::string name = "frame " + std::to_string(frame.number);
  const std::size_t pixels = frame.width > 0 && frame.height > 0
                                 ? static_cast<std::size_t>(frame.width) * frame.height
                                 : 0;
  if (frame.width != intrinsics.width || frame.height != intrinsics.height) {
    check.fault = FrameFault::WrongSize;
    check.detail = name + " is " + sizeText(frame.width, frame.height) + ", the camera says " +
                   sizeText(intrinsics.width, intrinsics.height);
  } else if (frame.colorBgr.size() != 3 * pixels) {
    check.fault = FrameFault::WrongSize;
    check.detail = name + ": colour image has " + std::to_string(frame.colorBgr.size()) +
                   " bytes, " + sizeText(frame.width, frame.height) + " needs " +
                   std::to_string(3 * pixels);
  } else if (frame.hasDepth() && frame.depth.size() != pixels) {
    check.fault = FrameFault::WrongSize;
    check.detail = name + ": depth image has " + std::to_string(frame.depth.size()) + " pixels, " +
                   sizeText(frame.width, frame.height) + " needs " + std::to_string(pixels);
  } else if (frame.hasDepth()) {
    check.depthNoiseFraction = depthNoiseFraction(frame, depth);
    if (check.depthNoiseFraction > 0.5) {
      check.fault = FrameFault::GarbageDepth;
      check.detail = name + ": depth is noise (most pixels out of range or jumping)";
    }
  }
  return check;
}

double MarkerStageSummary::measuredRate_Hz() const {
  if (frames < 2 || lastTime_s <= firstTime_s) return 0;
  return (frames - 1) / (lastTime_s - firstTime_s);
}

namespace {

// Whether quad lies within one of its own sides of the border of a width x height image.
bool nearImageBorder(const algo::MarkerQuad& quad, int width, int height) {
  double u0 = quad[0].u, u1 = quad[0].u, v0 = quad[0].v, v1 = quad[0].v;
  for (const algo::Pixel& p : quad) {
    u0 = std::min(u0, p.u);
    u1 = std::max(u1, p.u);
    v0 = std::min(v0, p.v);
    v1 = std::max(v1, p.v);
  }
  const double side = std::max(u1 - u0, v1 - v0);
  return u0 < side || v0 < side || width - u1 < side || height - v1 < side;
}

}  // namespace

// One marker's current run of lost frames, for MarkerStageCounts::outOfView.
struct LostRun {
  std::size_t frames = 0;     // lost frames in the run so far
  bool startsAtEdge = false;  // seen near the border just before it
  bool lastSeenAtEdge = false;
};

struct MarkerPipeline::State {
  hal::CameraInfo camera;
  MarkerPipelineSettings settings;
  algo::PinholeIntrinsics intrinsics;
  algo::MarkerTracker tracker;
  MarkerStageSummary summary;
  std::vector<double> intervals_s;
  std::array<LostRun, 3> lostRuns;
  std::array<std::size_t, 3> outOfViewClosed{};  // in runs that have ended

  State(const hal::CameraInfo& c, const MarkerPipelineSettings& s)
      : camera(c), settings(s), tracker(s.tracker) {}
};

MarkerPipeline::MarkerPipeline(const hal::CameraInfo& camera,
                               const MarkerPipelineSettings& settings)
    : state_(std::make_unique<State>(camera, settings)) {
  const hal::Intrinsics& k = camera.intrinsics;
  if (k.width <= 0 || k.height <= 0 || !(k.fx > 0) || !(k.fy > 0))
    throw std::invalid_argument("camera intrinsics must have positive width, height, fx, fy");
  state_->intrinsics = {k.fx, k.fy, k.cx, k.cy};
  MarkerStageSummary& s = state_->summary;
  s.mounting = chooseMounting(camera, settings.mounting, settings.mountingSource, settings.gravity,
                              settings.side);
}

MarkerPipeline::~MarkerPipeline() = default;
MarkerPipeline::MarkerPipeline(MarkerPipeline&&) noexcept = default;
MarkerPipeline& MarkerPipeline::operator=(MarkerPipeline&&) noexcept = default;

MarkerSample MarkerPipeline::process(const hal::Frame& frame) {
  State& st = *state_;
  const FrameCheck check = checkFrame(frame, st.camera.intrinsics, st.settings.depth);
  if (check.fault == FrameFault::WrongSize) throw std::invalid_argument(check.detail);
  // Noise in the depth must not become a position metres away (the lifting's median
  // fallback would take it): such a frame is tracked in the image only.
  const bool useDepth = frame.hasDepth() && check.usable();
  MarkerStageSummary& sum = st.summary;
  if (check.fault == FrameFault::GarbageDepth) ++sum.framesGarbageDepth;
  if (sum.frames > 0) {
    const double dt = frame.deviceTime_s - sum.lastTime_s;
    st.intervals_s.push_back(dt);
    sum.maxInterval_s = std::max(sum.maxInterval_s, dt);
  } else {
    sum.firstTime_s = frame.deviceTime_s;
  }
  sum.lastTime_s = frame.deviceTime_s;
  ++sum.frames;

  MarkerSample sample;
  sample.time_s = frame.deviceTime_s;
  const double depthFactor = frame.depthFactor > 0 ? frame.depthFactor : st.camera.depthFactor;
  const algo::DepthView depth{frame.width, frame.height, 2 * frame.width, frame.depth.data(),
                              depthFactor};
  const auto trackStart = std::chrono::steady_clock::now();
  const algo::TrackerOutput tracked = st.tracker.process(
      algo::ImageView{frame.width, frame.height, 3 * frame.width, frame.colorBgr.data()},
      useDepth ? &depth : nullptr);
  sum.trackingTime_s += secondsSince(trackStart);
  sum.fullFrameDetections += tracked.stats.fullFrameDetections;
  sum.roiDetections += tracked.stats.roiDetections;
  sum.kltMarkerFrames += tracked.stats.kltMarkers;
  sum.blobSearches += tracked.stats.blobMarkers;

  const auto liftStart = std::chrono::steady_clock::now();
  if (useDepth) ++sum.framesWithDepth;
  for (int i = 0; i < algo::kMarkerCount; ++i) {
    const algo::MarkerObservation& obs = tracked.markers[i];
    MarkerStageCounts& counts = sum.markers[i];
    sample.state[i] = obs.state;
    sample.byBlob[i] = obs.byBlob;
    switch (obs.state) {
      case algo::MarkerState::Detected:
        ++counts.detected;
        break;
      case algo::MarkerState::Tracked:
        ++counts.tracked;
        if (obs.byBlob) ++counts.byBlob;
        break;
      case algo::MarkerState::Lost:
        ++counts.lost;
        if (st.lostRuns[i].frames++ == 0) st.lostRuns[i].startsAtEdge = st.lostRuns[i].lastSeenAtEdge;
        continue;
    }
    LostRun& run = st.lostRuns[i];
    run.lastSeenAtEdge = nearImageBorder(obs.corners, frame.width, frame.height);
    if (run.frames > 0 && (run.startsAtEdge || run.lastSeenAtEdge))
      st.outOfViewClosed[i] += run.frames;
    run.frames = 0;
    sample.centre_px[i] = obs.centre;
    // A blob position keeps the track (the next frames' search) but is too coarse for the
    // IK (a median 8-14 mm off at 400 deg/s, with tails of centimetres, in
    // bench_fast_tracking): it gets no 3D position, and the gap filling or the occlusion IK
    // bridges it.
    if (useDepth && !obs.byBlob) {
      const algo::LiftedMarker lifted =
          algo::liftMarker(depth, obs.corners, st.intrinsics, st.settings.depth);
      sample.camera_m[i] = lifted.camera_m;
    }
    if (algo::isMissing(sample.camera_m[i])) ++counts.noDepth;
  }
  sample.body_m = algo::toBodyRelativeToShoulder(sum.mounting.bodyFromCamera, sample.camera_m);
  for (int i = 0; i < algo::kMarkerCount; ++i) {
    sample.bodyAxes_m[i] = algo::rotate(sum.mounting.bodyFromCamera, sample.camera_m[i]);
    if (algo::isMissing(sample.bodyAxes_m[i])) ++sum.markers[i].missing3d;
  }
  sum.liftingTime_s += secondsSince(liftStart);

  if (!st.intervals_s.empty()) {
    // Median of the intervals so far, cheap enough (one nth_element on a copy) only at the
    // end; here just keep it roughly current every 256 frames.
    if (sum.frames % 256 == 0 || sum.frames < 4) {
      std::vector<double> copy = st.intervals_s;
      std::nth_element(copy.begin(), copy.begin() + copy.size() / 2, copy.end());
      sum.medianInterval_s = copy[copy.size() / 2];
    }
  }
  return sample;
}

const MarkerStageSummary& MarkerPipeline::summary() const {
  State& st = *state_;
  for (int i = 0; i < algo::kMarkerCount; ++i) {
    const LostRun& run = st.lostRuns[i];
    st.summary.markers[i].outOfView = st.outOfViewClosed[i] + (run.startsAtEdge ? run.frames : 0);
  }
  if (!st.intervals_s.empty()) {
    std::vector<double> copy = st.intervals_s;
    std::nth_element(copy.begin(), copy.begin() + copy.size() / 2, copy.end());
    st.summary.medianInterval_s = copy[copy.size() / 2];
  }
  return st.summary;
}

}  // namespace armcap::daemon
