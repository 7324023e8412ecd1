// The camera's mounting on the appliance: the button's long press, the calibration capture,
// the mounting files in the state folder, and the mounting every session records with.
#include "appliance_impl.h"

#include <armcap/daemon/log.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>

namespace armcap::daemon {

namespace {

nlohmann::json numberOrNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nullptr; }

std::optional<Mounting> readIfPresent(const std::string& path) {
  if (!std::filesystem::exists(path)) return std::nullopt;
  try {
    return readMountingFile(path);
  } catch (const std::exception& e) {
    logError("calibration: %s; ignored", e.what());
    return std::nullopt;
  }
}

}  // namespace

std::string Appliance::Impl::mountingPath() const {
  return config.storage.stateDir + "/mounting.json";
}

std::string Appliance::Impl::lastAttemptPath() const {
  return config.storage.stateDir + "/mounting-last-attempt.json";
}

// Button: a press in Idle waits for its release (a short press starts a session) or for
// long_press_s held (a calibration, started while the button is still down); elsewhere a
// press acts at once, as it always did (stop a session, cancel a job for a new one).
void Appliance::Impl::onButton(const hal::GpioEvents& events) {
  struct Edge {
    double t_s;
    bool pressed;
    double held_s;
  };
  std::vector<Edge> edges;
  for (const hal::ButtonPress& p : events.presses) edges.push_back({p.monotonic_s, true, 0});
  for (const hal::ButtonRelease& r : events.releases)
    edges.push_back({r.monotonic_s, false, r.held_s});
  std::stable_sort(edges.begin(), edges.end(),
                   [](const Edge& a, const Edge& b) { return a.t_s < b.t_s; });
  for (const Edge& e : edges) {
    if (e.pressed) {
      if (machine.state() == BoxState::Idle) {
        buttonDownSince_s = e.t_s;
        longPressFired = false;
      } else {
        buttonDownSince_s.reset();
        handle(SessionEvent::ButtonPress);
      }
      continue;
    }
    if (!buttonDownSince_s) continue;  // the release of a press already acted on
    const bool wasLong = longPressFired || e.held_s >= config.gpio.longPress_s;
    buttonDownSince_s.reset();
    if (longPressFired) continue;
    handle(wasLong ? SessionEvent::CalibrationRequest : SessionEvent::ButtonPress);
  }
}

void Appliance::Impl::checkLongPress(double now_s) {
  if (!buttonDownSince_s || longPressFired) return;
  if (now_s - *buttonDownSince_s < config.gpio.longPress_s) return;
  longPressFired = true;
  logInfo("button held %.1f s: calibration", config.gpio.longPress_s);
  handle(SessionEvent::CalibrationRequest);
}

void Appliance::Impl::startCalibration() {
  const algo::Side side = algo::parseSide(config.subject.side).value_or(algo::Side::Right);
  calibrationStarted_s = monotonicSeconds();
  capture->beginCalibration(side, config.calibration.capture_s);
  logInfo("calibration: capturing the sheet for %.1f s (%s arm)", config.calibration.capture_s,
          algo::sideName(side));
}

// The capture ended: every attempt is kept in mounting-last-attempt.json; a good one also
// becomes mounting.json, the mounting of every later session.
void Appliance::Impl::finishCalibration(Mounting m, const SceneReference& reference) {
  if (machine.state() != BoxState::Calibrating) return;  // abandoned meanwhile
  m.measuredAt = isoUtc(wallClockUnix());
  m.capture = "live camera";
  m.camera = cameraDescription;
  try {
    writeMountingFile(lastAttemptPath(), m);
    if (m.usable()) writeMountingFile(mountingPath(), m);
  } catch (const std::exception& e) {
    logError("calibration: %s", e.what());
  }
  lastAttempt = m;
  const algo::MountingEstimate& e = m.estimate;
  if (m.usable()) {
    mounting = m;
    applyMounting();
    SceneReference kept = reference;
    kept.measuredAt = m.measuredAt;
    keepSceneReference(kept);
    logInfo("calibration: good (tilt %.1f, roll %.1f, yaw %.1f deg; %d of %d frames, spread "
            "%.2f deg); stored in %s",
            e.angles.tilt_deg, e.angles.roll_deg, e.angles.yaw_deg, e.framesUsed, e.framesSeen,
            e.spread_deg, mountingPath().c_str());
  } else {
    logWarning("calibration: %s: %s (%d frames seen); the previous mounting stays in use",
               algo::toString(e.verdict), e.reason.c_str(), e.framesSeen);
  }
  handle(SessionEvent::CalibrationFinished);
}

// A calibration whose capture never finished (no frame reached it) ends as too few frames.
void Appliance::Impl::watchCalibration() {
  if (machine.state() != BoxState::Calibrating) return;
  if (monotonicSeconds() - calibrationStarted_s < config.calibration.capture_s + 10.0) return;
  capture->cancelCalibration();
  Mounting m;
  m.side = algo::parseSide(config.subject.side).value_or(algo::Side::Right);
  m.estimate.reason = "no camera frame reached the calibration";
  finishCalibration(m, SceneReference{});
}

void Appliance::Impl::loadMountings() {
  mounting = readIfPresent(mountingPath());
  if (mounting && !mounting->usable()) mounting.reset();
  lastAttempt = readIfPresent(lastAttemptPath());
  if (mounting)
    logInfo("calibration: mounting measured %s (tilt %.1f deg) from %s",
            mounting->measuredAt.c_str(), mounting->estimate.angles.tilt_deg,
            mountingPath().c_str());
  else
    logWarning("calibration: none in %s: sessions run on gravity measured while idle, until "
               "then on the default mounting (%s)",
               mountingPath().c_str(), kMountingAssumed);
  applyMounting();
  loadCameraCheck();
}

// The marker pipeline's mounting (sessions opened from now on). A calibration of the other
// arm is not used: the sheet's arrow, hence the body frame, differs by side.
void Appliance::Impl::applyMounting() {
  std::lock_guard<std::mutex> lock(settingsMutex);
  pipeline.markers.mounting.reset();
  pipeline.markers.mountingSource.clear();
  // Gravity serves only a box without a calibration (chooseMounting's order).
  pipeline.markers.gravity = mounting ? std::nullopt : gravity;
  if (!mounting) return;
  if (mounting->side != pipeline.markers.side) {
    logWarning("calibration: %s was measured for the %s arm, sessions are of the %s arm: "
               "not used; calibrate again",
               mountingPath().c_str(), algo::sideName(mounting->side),
               algo::sideName(pipeline.markers.side));
    return;
  }
  pipeline.markers.mounting = mounting;
  pipeline.markers.mountingSource = "mounting file " + mountingPath();
}

// A gravity measurement of the camera checks while not calibrated: sessions from now on
// use it (the newest; one that found nothing leaves the previous one in use).
void Appliance::Impl::keepGravity(const GravityMeasurement& measured, double cost_s) {
  if (mounting) return;
  const algo::GravityEstimate& e = measured.estimate;
  if (!e.found()) {
    logInfo("gravity: not measured (%s)%s", e.reason.c_str(),
            gravity ? "; the previous measurement stays in use" : "");
    return;
  }
  const bool first = !gravity || gravity->source != measured.source ||
                     gravity->estimate.status != e.status;
  gravity = measured;
  gravityMeasuredAt = isoUtc(wallClockUnix());
  applyMounting();
  const std::string status = mountingStatusText(MountingKind::Gravity, e.status);
  if (!first) return;
  if (e.rollMeasured())
    logInfo("gravity: %s, tilt %.1f +- %.1f deg, roll %.1f +- %.1f deg (measured in %.1f ms, "
            "on the check thread); sessions use it (%s)",
            measured.source.c_str(), e.tilt_deg, e.tiltUncertainty_deg, e.roll_deg,
            e.rollUncertainty_deg, 1e3 * cost_s, status.c_str());
  else
    logInfo("gravity: %s, tilt %.1f +- %.1f deg, roll not measured (measured in %.1f ms, "
            "on the check thread); sessions use it (%s)",
            measured.source.c_str(), e.tilt_deg, e.tiltUncertainty_deg, 1e3 * cost_s,
            status.c_str());
}

std::string Appliance::Impl::sessionMountingJson(const MountingChoice& choice) const {
  nlohmann::json j = {{"calibrated", choice.calibrated()},
                      {"kind", mountingKindName(choice.kind)},
                      {"status", choice.status()},
                      {"source", choice.source},
                      {"measured_at", nullptr},
                      {"tilt_deg", nullptr},
                      {"camera_moved", false},
                      {"camera_check", cameraCheck.status}};
  if (choice.kind == MountingKind::Gravity && gravity) {
    const algo::GravityEstimate& e = gravity->estimate;
    j["measured_at"] = gravityMeasuredAt;
    j["tilt_deg"] = numberOrNull(e.tiltMeasured() ? e.tilt_deg : std::nan(""));
    j["roll_deg"] = numberOrNull(e.rollMeasured() ? e.roll_deg : std::nan(""));
    j["tilt_uncertainty_deg"] = numberOrNull(e.tiltUncertainty_deg);
  }
  if (mounting && choice.kind == MountingKind::Calibration) {
    j["measured_at"] = mounting->measuredAt;
    j["tilt_deg"] = numberOrNull(mounting->estimate.angles.tilt_deg);
    // Recorded after the camera moved: kept, and every output says its angles rest on a
    // mounting that no longer holds.
    if (cameraCheck.moved) {
      j["camera_moved"] = true;
      j["status"] = kCameraMoved;
      j["camera_moved_deg"] = numberOrNull(cameraCheck.movedAngle_deg);
      j["camera_moved_at"] = cameraCheck.movedAt;
    }
  }
  return j.dump();
}

MountingChoice Appliance::Impl::currentMounting() {
  MarkerPipelineSettings markers;
  {
    std::lock_guard<std::mutex> lock(settingsMutex);
    markers = pipeline.markers;
  }
  try {
    return chooseMounting(cameraInfo.value_or(hal::CameraInfo{}), markers.mounting,
                          markers.mountingSource, markers.gravity, markers.side);
  } catch (const std::invalid_argument&) {  // applyMounting keeps the other side's out
    return chooseMounting(cameraInfo.value_or(hal::CameraInfo{}), std::nullopt, "", std::nullopt,
                          markers.side);
  }
}

MountingStatus Appliance::Impl::mountingStatus() {
  const MountingChoice now = currentMounting();
  MountingStatus s;
  s.calibrated = now.calibrated();
  s.kind = mountingKindName(now.kind);
  s.source = now.source;
  s.status = now.kind == MountingKind::Calibration && cameraCheck.moved ? kCameraMoved : now.status();
  s.cameraCheck = cameraCheck;
  if (now.kind == MountingKind::Calibration && mounting) {
    const algo::MountingEstimate& e = mounting->estimate;
    s.measuredAt = mounting->measuredAt;
    s.tilt_deg = e.angles.tilt_deg;
    s.roll_deg = e.angles.roll_deg;
    s.yaw_deg = e.angles.yaw_deg;
    s.verdict = algo::toString(e.verdict);
    s.reason = e.reason;
    s.spread_deg = e.spread_deg;
    s.framesUsed = e.framesUsed;
  } else if (now.kind == MountingKind::Gravity && gravity) {
    const algo::GravityEstimate& e = gravity->estimate;
    s.measuredAt = gravityMeasuredAt;
    s.tilt_deg = e.tiltMeasured() ? e.tilt_deg : std::nan("");
    s.roll_deg = e.rollMeasured() ? e.roll_deg : std::nan("");
    s.reason = e.reason;
  }
  if (lastAttempt) {
    s.lastAttemptAt = lastAttempt->measuredAt;
    s.lastAttemptVerdict = algo::toString(lastAttempt->estimate.verdict);
    s.lastAttemptReason = lastAttempt->estimate.reason;
  }
  return s;
}

}  // namespace armcap::daemon
