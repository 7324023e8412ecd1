// "Camera moved": the still scene kept at each good calibration, the checks between sessions
// and what a moved camera changes (status, LEDs, the log, the sessions' mounting).
//
// A check takes [calibration] check_frames consecutive frames while the box is idle or
// recording, every check_interval_s and on the first frames of each session (the capture
// thread samples them first), and estimates the camera's rotation against the reference
// (armcap/algo/camera_motion.h). One check above moved_threshold_deg asks for a second one
// a second later (another group of frames): only two in a row make the camera "moved",
// which stays (and survives a restart, camera-moved.json) until a new calibration. A check
// that cannot tell (the view blocked, too little of the scene left) says "not measured"
// and changes nothing.
#include "appliance_impl.h"

#include <armcap/daemon/log.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace armcap::daemon {

namespace {

constexpr double kConfirmAfter_s = 1.0;  // the second check of a rotation over the threshold
constexpr double kFirstCheckAfter_s = 2.0;

}  // namespace

std::string Appliance::Impl::sceneReferencePath() const {
  return config.storage.stateDir + "/scene-reference.json";
}

std::string Appliance::Impl::cameraMovedPath() const {
  return config.storage.stateDir + "/camera-moved.json";
}

// Start-up: the reference of the mounting in use (none without a calibration) and whether
// the camera had been found moved.
void Appliance::Impl::loadCameraCheck() {
  sceneReference.reset();
  cameraCheck = CameraCheckStatus{};
  nextCameraCheck_s = monotonicSeconds() + kFirstCheckAfter_s;
  if (!mounting) return;  // no calibration, no reference: never "moved", gravity measured
  if (!std::filesystem::exists(sceneReferencePath())) {
    cameraCheck.status = "no reference (calibrate again to check the camera)";
    logWarning("camera check: %s missing: the camera is not checked until the next calibration",
               sceneReferencePath().c_str());
    return;
  }
  try {
    sceneReference =
        std::make_shared<const SceneReference>(readSceneReference(sceneReferencePath()));
  } catch (const std::exception& e) {
    cameraCheck.status = "no reference (calibrate again to check the camera)";
    logError("camera check: %s; the camera is not checked until the next calibration", e.what());
    return;
  }
  cameraCheck.status = "not checked yet";
  nextCameraCheck_s = monotonicSeconds() + kFirstCheckAfter_s;
  if (!std::filesystem::exists(cameraMovedPath())) return;
  std::ifstream in(cameraMovedPath());
  std::stringstream text;
  text << in.rdbuf();
  const nlohmann::json j = nlohmann::json::parse(text.str(), nullptr, false);
  if (!j.is_object()) return;
  cameraCheck.moved = true;
  cameraCheck.status = kCameraMoved;
  cameraCheck.movedAngle_deg = j.value("angle_deg", std::nan(""));
  cameraCheck.movedAt = j.value("detected_at", "");
  logWarning("camera check: %s (%.1f deg, found %s)", kCameraMoved, cameraCheck.movedAngle_deg,
             cameraCheck.movedAt.c_str());
}

// A good calibration: its still scene becomes the reference, and a moved camera is cleared.
void Appliance::Impl::keepSceneReference(const SceneReference& reference) {
  std::error_code ignored;
  std::filesystem::remove(cameraMovedPath(), ignored);
  cameraCheck = CameraCheckStatus{};
  cameraChecksOverThreshold = 0;
  cameraCheckPending = false;  // an answer still coming compares with the old reference
  sceneReference.reset();
  if (reference.frames == 0 && !reference.gravity) {
    cameraCheck.status = "no reference (the calibration capture had no depth)";
    logWarning("camera check: no depth in the calibration capture: the camera is not checked");
    return;
  }
  try {
    writeSceneReference(sceneReferencePath(), reference);
  } catch (const std::exception& e) {
    logError("camera check: %s", e.what());
  }
  sceneReference = std::make_shared<const SceneReference>(reference);
  cameraCheck.status = "not checked yet";
  nextCameraCheck_s = monotonicSeconds() + kFirstCheckAfter_s;
  logInfo("camera check: reference of the still scene kept (%d frames, gravity %s) in %s",
          reference.frames, reference.gravity ? reference.gravity->source.c_str() : "not found",
          sceneReferencePath().c_str());
}

// tick(): a check is due while idle or recording (a calibration's frames are its own).
// Without a calibration the same checks, while idle, measure only gravity: the mounting of
// the next sessions. A session that started before any gravity was measured (within
// seconds of start-up) has it measured once on its own frames.
void Appliance::Impl::scheduleCameraCheck(double now_s) {
  if (!capture || cameraCheckPending || now_s < nextCameraCheck_s) return;
  const BoxState s = machine.state();
  if ((s != BoxState::Idle && s != BoxState::Recording) || !machine.cameraAvailable()) return;
  if (sceneReference) {
    cameraCheckId = capture->beginCameraCheck(sceneReference, config.calibration.checkFrames);
    cameraCheckGravityOnly = false;
  } else if (!mounting && s == BoxState::Idle) {
    cameraCheckId = capture->beginCameraCheck(nullptr, config.calibration.checkFrames);
    cameraCheckGravityOnly = true;
  } else if (sessionOnDefaultMounting() && !sessionGravityChecked) {
    cameraCheckId = capture->beginCameraCheck(nullptr, config.calibration.checkFrames, true);
    cameraCheckGravityOnly = true;
    sessionGravityChecked = true;
  } else {
    return;
  }
  cameraCheckPending = true;
}

bool Appliance::Impl::sessionOnDefaultMounting() const {
  return sessionId != 0 && !mounting && sessionMounting &&
         sessionMounting->kind == MountingKind::Default;
}

// Gravity measured while a session on the default mounting records: the session is
// processed on it (its samples are kept in camera coordinates, the rotation applied then).
void Appliance::Impl::giveGravityToSession() {
  if (!sessionOnDefaultMounting() || !gravity) return;
  const MountingChoice choice = currentMounting();
  if (choice.kind != MountingKind::Gravity) return;
  try {
    storage->setBodyFromCamera(sessionId, choice.bodyFromCamera);
    storage->setSessionMounting(sessionId, sessionMountingJson(choice));
    sessionMounting = choice;
    logInfo("session %lld: %s, measured on its first frames", static_cast<long long>(sessionId),
            choice.status().c_str());
  } catch (const StorageError& e) {
    logError("session %lld: %s", static_cast<long long>(sessionId), e.what());
  }
}

void Appliance::Impl::finishCameraCheck(const CameraCheckResult& result) {
  // An answer to a request made before a calibration replaced the reference (its frames
  // may be older than the new reference, its evaluation finished after it).
  if (!cameraCheckPending || result.id != cameraCheckId) return;
  cameraCheckPending = false;
  const double now = monotonicSeconds();
  nextCameraCheck_s = now + config.calibration.checkInterval_s;
  logDebug("camera check: gravity measured in %.1f ms (%s: %s)",
           1e3 * result.gravityCost_s, result.gravity.source.c_str(),
           result.gravity.estimate.reason.c_str());
  if (cameraCheckGravityOnly) {
    keepGravity(result.gravity, result.gravityCost_s);
    giveGravityToSession();
    // A session that started while an idle check took its frames: measured on its own now.
    if (sessionOnDefaultMounting() && !sessionGravityChecked) nextCameraCheck_s = now;
    refreshStatus();
    return;
  }
  // The camera's rotation: the depth's, and the change of gravity where both were measured
  // (it sees tilt and roll however little of the scene pins them); the larger counts.
  algo::CameraRotation r = result.rotation;
  GravityChange g;
  g.reason = "no gravity at calibration";
  if (sceneReference && sceneReference->gravity)
    g = compareGravity(*sceneReference->gravity, result.gravity);
  cameraCheck.lastCheckedAt = isoUtc(wallClockUnix());
  cameraCheck.lastReason = r.reason + "; " + g.reason;
  cameraCheck.lastAngle_deg = r.measured ? r.angle_deg : std::nan("");
  cameraCheck.lastGravityChange_deg = g.measured ? g.angle_deg : std::nan("");
  if (g.measured && (!r.measured || g.angle_deg > r.angle_deg)) {
    r.measured = true;
    r.angle_deg = g.angle_deg;
    r.tilt_deg = g.tilt_deg;
    r.roll_deg = g.roll_deg;
    r.yaw_deg = std::nan("");  // gravity does not see it
  }
  r.reason = cameraCheck.lastReason;
  if (!r.measured) {
    if (!cameraCheck.moved) cameraCheck.status = "not measured";
    logInfo("camera check: not measured: %s", r.reason.c_str());
    refreshStatus();
    return;
  }
  const double threshold = config.calibration.movedThreshold_deg;
  if (r.angle_deg <= threshold) {
    cameraChecksOverThreshold = 0;
    if (!cameraCheck.moved) cameraCheck.status = "ok";
    logDebug("camera check: %s", r.reason.c_str());
    refreshStatus();
    return;
  }
  if (cameraCheck.moved) return;
  if (++cameraChecksOverThreshold < 2) {
    logInfo("camera check: %s; over %.1f deg: checking again", r.reason.c_str(), threshold);
    nextCameraCheck_s = now + kConfirmAfter_s;
    return;
  }
  cameraCheck.moved = true;
  cameraCheck.status = kCameraMoved;
  cameraCheck.movedAngle_deg = r.angle_deg;
  cameraCheck.movedAt = cameraCheck.lastCheckedAt;
  logWarning(
      "camera check: %s: the camera turned %.1f deg since its calibration %s (tilt %.1f, "
      "roll %.1f, yaw %.1f deg); sessions are recorded and flagged until then",
      kCameraMoved, r.angle_deg, mounting ? mounting->measuredAt.c_str() : "", r.tilt_deg,
      r.roll_deg, r.yaw_deg);
  try {
    const nlohmann::json j = {{"angle_deg", r.angle_deg},
                              {"tilt_deg", r.tilt_deg},
                              {"roll_deg", r.roll_deg},
                              {"yaw_deg", r.yaw_deg},
                              {"detected_at", cameraCheck.movedAt},
                              {"check", r.reason}};
    writeFileAtomically(cameraMovedPath(), j.dump(2) + "\n", "camera-moved state");
  } catch (const std::exception& e) {
    logError("camera check: %s: %s", cameraMovedPath().c_str(), e.what());
  }
  // Found while recording: the session says so too.
  if (sessionId != 0 && sessionMounting) {
    try {
      storage->setSessionMounting(sessionId, sessionMountingJson(*sessionMounting));
    } catch (const StorageError& e) {
      logError("session %lld: %s", static_cast<long long>(sessionId), e.what());
    }
  }
  refreshStatus();
}

}  // namespace armcap::daemon
