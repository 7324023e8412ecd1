// The mounting file, the sheet calibrator over camera frames, and the choice of a run's
// body_from_camera.
#include <armcap/daemon/mounting.h>

#include <armcap/algo/depth_lifting.h>
#include <armcap/algo/markers.h>
#include <armcap/daemon/camera_factory.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace armcap::daemon {

namespace {

using json = nlohmann::json;

algo::MountingVerdict verdictFromName(const std::string& name, const std::string& where) {
  for (algo::MountingVerdict v :
       {algo::MountingVerdict::Good, algo::MountingVerdict::TooFewFrames,
        algo::MountingVerdict::BoardNotUpright, algo::MountingVerdict::InconsistentFrames})
    if (name == algo::toString(v)) return v;
  throw std::runtime_error(where + ": unknown verdict \"" + name + "\"");
}

// NaN has no JSON form: null.
json number(double value) { return std::isfinite(value) ? json(value) : json(nullptr); }

double numberOr(const json& j, const char* key, double fallback) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : fallback;
}

}  // namespace

std::string mountingJson(const Mounting& m) {
  const algo::MountingEstimate& e = m.estimate;
  json j = {{"format", "armcap-mounting"},
            {"version", 1},
            {"verdict", algo::toString(e.verdict)},
            {"reason", e.reason},
            {"side", algo::sideName(m.side)},
            {"body_from_camera", m.usable() ? json(e.bodyFromCamera) : json(nullptr)},
            {"tilt_deg", m.usable() ? number(e.angles.tilt_deg) : json(nullptr)},
            {"roll_deg", m.usable() ? number(e.angles.roll_deg) : json(nullptr)},
            {"yaw_deg", m.usable() ? number(e.angles.yaw_deg) : json(nullptr)},
            {"frames_seen", e.framesSeen},
            {"frames_posed", e.framesPosed},
            {"frames_used", e.framesUsed},
            {"frames_with_depth_normal", e.framesWithDepthNormal},
            {"spread_deg", number(e.spread_deg)},
            {"reprojection_rms_px", number(e.reprojectionRms_px)},
            {"plane_rms_mm", number(1e3 * e.planeRms_m)},
            {"common_rejection", e.commonRejection},
            {"common_rejection_frames", e.commonRejectionCount},
            {"measured_at", m.measuredAt},
            {"capture", m.capture},
            {"camera", m.camera}};
  return j.dump(2) + "\n";
}

void writeMountingFile(const std::string& path, const Mounting& mounting) {
  writeFileAtomically(path, mountingJson(mounting), "mounting file");
}

Mounting readMountingFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read the mounting file");
  std::stringstream text;
  text << in.rdbuf();
  json j;
  try {
    j = json::parse(text.str());
  } catch (const json::exception&) {
    throw std::runtime_error(path + ": not JSON");
  }
  if (!j.is_object() || j.value("format", "") != "armcap-mounting")
    throw std::runtime_error(path + ": not an armcap mounting file (\"format\": \"armcap-mounting\")");
  if (j.value("version", 0) != 1)
    throw std::runtime_error(path + ": unsupported mounting file version");
  Mounting m;
  const std::optional<algo::Side> side = algo::parseSide(j.value("side", ""));
  if (!side) throw std::runtime_error(path + ": side must be \"left\" or \"right\"");
  m.side = *side;
  algo::MountingEstimate& e = m.estimate;
  e.verdict = verdictFromName(j.value("verdict", ""), path);
  e.reason = j.value("reason", "");
  if (e.verdict == algo::MountingVerdict::Good) {
    const json& r = j["body_from_camera"];
    if (!r.is_array() || r.size() != 9)
      throw std::runtime_error(path + ": body_from_camera must be 9 numbers");
    for (std::size_t i = 0; i < 9; ++i) {
      if (!r[i].is_number()) throw std::runtime_error(path + ": body_from_camera must be 9 numbers");
      e.bodyFromCamera[i] = r[i].get<double>();
    }
    // A rotation: R R^T = I and det R = +1 (to 1e-6).
    const algo::Mat3& a = e.bodyFromCamera;
    double worst = 0;
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) {
        double dot = 0;
        for (int c = 0; c < 3; ++c) dot += a[3 * i + c] * a[3 * k + c];
        worst = std::max(worst, std::abs(dot - (i == k ? 1.0 : 0.0)));
      }
    const double det = a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6]) +
                       a[2] * (a[3] * a[7] - a[4] * a[6]);
    if (worst > 1e-6 || !(det > 0))
      throw std::runtime_error(path + ": body_from_camera is not a rotation");
    e.angles = algo::mountingAngles(e.bodyFromCamera, m.side);
  }
  e.framesSeen = j.value("frames_seen", 0);
  e.framesPosed = j.value("frames_posed", 0);
  e.framesUsed = j.value("frames_used", 0);
  e.framesWithDepthNormal = j.value("frames_with_depth_normal", 0);
  e.spread_deg = numberOr(j, "spread_deg", algo::kNaN);
  e.reprojectionRms_px = numberOr(j, "reprojection_rms_px", algo::kNaN);
  e.planeRms_m = numberOr(j, "plane_rms_mm", algo::kNaN) / 1e3;
  e.commonRejection = j.value("common_rejection", "");
  e.commonRejectionCount = j.value("common_rejection_frames", 0);
  m.measuredAt = j.value("measured_at", "");
  m.capture = j.value("capture", "");
  m.camera = j.value("camera", "");
  return m;
}

struct SheetCalibrator::State {
  hal::CameraInfo camera;
  algo::Side side;
  Settings settings;
  algo::PinholeIntrinsics intrinsics;
  algo::MarkerDetector detector;
  std::vector<algo::BoardPose> poses;

  State(const hal::CameraInfo& c, algo::Side s, const Settings& st)
      : camera(c),
        side(s),
        settings(st),
        intrinsics{c.intrinsics.fx, c.intrinsics.fy, c.intrinsics.cx, c.intrinsics.cy},
        // The sheet's 70 mm markers are 19-23 px at 1.6-2 m: the arm markers' tuning fits.
        detector(algo::MarkerDictionary{algo::CalibrationBoard::kDictionary}, algo::DetectorParams{}) {}
};

SheetCalibrator::SheetCalibrator(const hal::CameraInfo& camera, algo::Side side,
                                 const Settings& settings) {
  const hal::Intrinsics& k = camera.intrinsics;
  if (k.width <= 0 || k.height <= 0 || !(k.fx > 0) || !(k.fy > 0))
    throw std::invalid_argument("camera intrinsics must have positive width, height, fx, fy");
  state_ = std::make_unique<State>(camera, side, settings);
}

SheetCalibrator::SheetCalibrator(const hal::CameraInfo& camera, algo::Side side)
    : SheetCalibrator(camera, side, Settings{}) {}

SheetCalibrator::~SheetCalibrator() = default;

bool SheetCalibrator::addFrame(const hal::Frame& frame) {
  State& st = *state_;
  algo::BoardPose pose;
  const hal::Intrinsics& k = st.camera.intrinsics;
  const std::size_t pixels = static_cast<std::size_t>(k.width) * k.height;
  if (frame.width != k.width || frame.height != k.height || frame.colorBgr.size() != 3 * pixels ||
      (frame.hasDepth() && frame.depth.size() != pixels)) {
    pose.reason = "frame of the wrong size";
  } else {
    const std::vector<algo::MarkerDetection> detections = st.detector.detect(
        algo::ImageView{frame.width, frame.height, 3 * frame.width, frame.colorBgr.data()});
    algo::DepthView depth;
    if (frame.hasDepth())
      depth = {frame.width, frame.height, 2 * frame.width, frame.depth.data(), frame.depthFactor};
    pose = algo::estimateBoardPose(detections, depth, st.intrinsics, st.settings.pose);
  }
  st.poses.push_back(pose);
  return pose.found;
}

int SheetCalibrator::framesSeen() const { return static_cast<int>(state_->poses.size()); }

int SheetCalibrator::framesPosed() const {
  int n = 0;
  for (const algo::BoardPose& p : state_->poses) n += p.found ? 1 : 0;
  return n;
}

Mounting SheetCalibrator::result() const {
  const State& st = *state_;
  Mounting m;
  m.side = st.side;
  m.estimate = algo::estimateMounting(st.poses, st.side, std::nullopt, st.settings.mounting);
  m.camera = st.camera.device + (st.camera.serial.empty() ? "" : " " + st.camera.serial);
  return m;
}

std::vector<std::array<algo::Pixel, 4>> SheetCalibrator::sheetOutlines(double margin_m) const {
  using Board = algo::CalibrationBoard;
  const State& st = *state_;
  const double x0 = -Board::kBoardLeft_m - margin_m;
  const double x1 = Board::kPageWidth_m - Board::kBoardLeft_m + margin_m;
  const double y0 = -Board::kBoardTop_m - margin_m;
  const double y1 = Board::kPageHeight_m - Board::kBoardTop_m + margin_m;
  const double corners[4][2] = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
  std::vector<std::array<algo::Pixel, 4>> out;
  for (const algo::BoardPose& pose : st.poses) {
    if (!pose.found) continue;
    // p_C = R_SC^T p_S + origin_C.
    const algo::Mat3& r = pose.boardFromCamera;
    std::array<algo::Pixel, 4> quad;
    bool inFront = true;
    for (int i = 0; i < 4; ++i) {
      const double x = corners[i][0], y = corners[i][1];
      const double px = r[0] * x + r[3] * y + pose.origin_C.x;
      const double py = r[1] * x + r[4] * y + pose.origin_C.y;
      const double pz = r[2] * x + r[5] * y + pose.origin_C.z;
      inFront = inFront && pz > 0.05;
      quad[i] = {st.intrinsics.fx * px / pz + st.intrinsics.cx,
                 st.intrinsics.fy * py / pz + st.intrinsics.cy};
    }
    if (inFront) out.push_back(quad);
  }
  return out;
}

Mounting calibrateRecording(const std::string& capture, algo::Side side,
                            const std::function<void(int)>& onFrame) {
  CameraSettings settings;
  settings.backend = "replay";
  settings.realtime = false;
  settings.replay.path = capture;
  hal::Result<std::unique_ptr<hal::Camera>> made = makeCamera(settings);
  if (!made) throw std::runtime_error(made.status().message());
  hal::Camera& camera = *made.value();
  if (const hal::Status s = camera.open(); !s) throw std::runtime_error(s.message());
  SheetCalibrator calibrator(camera.info(), side);
  if (const hal::Status s = camera.start(); !s) throw std::runtime_error(s.message());
  for (int timeouts = 0;;) {
    hal::Frame frame;
    const hal::ReadStatus status = camera.read(frame, 1000);
    if (status == hal::ReadStatus::EndOfStream) break;
    if (status == hal::ReadStatus::Timeout) {
      if (++timeouts > 10) throw std::runtime_error(capture + ": no frame for 10 s");
      continue;
    }
    if (status != hal::ReadStatus::Frame) {
      const std::string why = camera.lastError() ? "device lost" : camera.lastError().message();
      throw std::runtime_error(capture + ": " + why);
    }
    timeouts = 0;
    calibrator.addFrame(frame);
    if (onFrame) onFrame(calibrator.framesSeen());
  }
  camera.close();
  Mounting m = calibrator.result();
  m.capture = capture;
  return m;
}

const char* mountingKindName(MountingKind kind) {
  switch (kind) {
    case MountingKind::Recording:
      return "recording";
    case MountingKind::Camera:
      return "camera";
    case MountingKind::Calibration:
      return "calibration";
    case MountingKind::Gravity:
      return "gravity";
    case MountingKind::Default:
      return "default";
  }
  return "default";
}

std::string mountingStatusText(MountingKind kind, algo::GravityStatus gravity) {
  switch (kind) {
    case MountingKind::Recording:
    case MountingKind::Calibration:
      return "calibrated";
    case MountingKind::Camera:
      return "mounting given by the camera (not calibrated)";
    case MountingKind::Gravity:
      return gravity == algo::GravityStatus::Found
                 ? "gravity only: tilt and roll measured, yaw assumed (not calibrated)"
             : gravity == algo::GravityStatus::RollOnly
                 ? "gravity only: roll measured, tilt and yaw assumed (not calibrated)"
                 : "gravity only: tilt measured, roll and yaw assumed (not calibrated)";
    case MountingKind::Default:
      break;
  }
  return kMountingAssumed;
}

std::string MountingChoice::status() const { return mountingStatusText(kind, gravity); }

MountingChoice chooseMounting(const hal::CameraInfo& camera,
                              const std::optional<Mounting>& measured,
                              const std::string& measuredSource,
                              const std::optional<GravityMeasurement>& gravity, algo::Side side) {
  MountingChoice c;
  if (!camera.bodyFromCamera && measured && measured->usable() && measured->side != side)
    throw std::invalid_argument(measuredSource + " was measured for the " +
                                algo::sideName(measured->side) + " arm, this run is the " +
                                algo::sideName(side) +
                                " arm: calibrate again with the sheet's arrow for this side");
  if (camera.bodyFromCamera) {
    std::copy(camera.bodyFromCamera->begin(), camera.bodyFromCamera->end(),
              c.bodyFromCamera.begin());
    // A recording's camera.json (the replay backend reads it), or a live camera's own.
    const bool recording = camera.backend == "replay";
    c.kind = recording ? MountingKind::Recording : MountingKind::Camera;
    c.source = recording ? "camera.json" : "the camera (" + camera.backend + ")";
  } else if (measured && measured->usable()) {
    c.bodyFromCamera = measured->estimate.bodyFromCamera;
    c.kind = MountingKind::Calibration;
    c.source = measuredSource;
  } else if (gravity && gravity->estimate.found()) {
    c.bodyFromCamera = algo::bodyFromCameraForGravity(gravity->estimate.down, side);
    c.kind = MountingKind::Gravity;
    c.source = gravity->source;
    c.gravity = gravity->estimate.status;
  } else {
    c.bodyFromCamera = algo::defaultBodyFromCamera(side);
    c.kind = MountingKind::Default;
    c.source = side == algo::Side::Right ? "default mounting (right arm)"
                                         : "default mounting (left arm)";
  }
  return c;
}

}  // namespace armcap::daemon
