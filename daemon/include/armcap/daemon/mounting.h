// The camera's mounting (algo/calibration.md): measured from a capture of the calibration sheet,
// kept in a mounting file, and chosen for a run.
//
//   frames (any camera) -> SheetCalibrator (sheet detection, per-frame pose) -> Mounting
//   Mounting <-> mounting file (JSON, below)         -> MarkerPipelineSettings::mounting
#pragma once

#include <armcap/algo/calibration.h>
#include <armcap/algo/gravity.h>
#include <armcap/daemon/state_file.h>  // writeFileAtomically, for the state folder's files
#include <armcap/hal/frame.h>

#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace armcap::daemon {

/// A measured mounting and what it was measured from.
struct Mounting {
  algo::Side side = algo::Side::Right;
  algo::MountingEstimate estimate;
  std::string measuredAt;  ///< ISO 8601 UTC, "2026-12-19T21:10:00Z"
  std::string capture;     ///< what was captured: a recording's path, or "live camera"
  std::string camera;      ///< the camera's model and serial, when known

  bool usable() const { return estimate.verdict == algo::MountingVerdict::Good; }
};

/// The mounting file, JSON:
///   {"format": "armcap-mounting", "version": 1, "verdict": "good", "reason": "...",
///    "side": "right", "body_from_camera": [9 numbers, row-major, p_B = R_BC p_C],
///    "tilt_deg", "roll_deg", "yaw_deg", "frames_seen", "frames_posed", "frames_used",
///    "frames_with_depth_normal", "spread_deg", "reprojection_rms_px", "plane_rms_mm",
///    "measured_at", "capture", "camera"}
/// A mounting whose verdict is not good is written too (with body_from_camera null), so the
/// installer sees why; it is never used for a session.
std::string mountingJson(const Mounting& mounting);
/// Writes the file atomically (writeFileAtomically). Throws std::runtime_error naming the path.
void writeMountingFile(const std::string& path, const Mounting& mounting);
/// Reads a mounting file. Throws std::runtime_error "<path>: <problem>" for a file that is
/// missing, not JSON, or not a mounting file (its rotation must be orthonormal, det +1).
Mounting readMountingFile(const std::string& path);

/// Sheet detection and pose, one frame at a time, then the mounting: what `armcap calibrate`
/// runs over a recording and armcapd over its live camera. Not thread-safe.
class SheetCalibrator {
 public:
  struct Settings {
    algo::BoardPoseParams pose;
    algo::MountingParams mounting;
  };
  /// Throws std::invalid_argument for intrinsics without positive size and focal lengths.
  SheetCalibrator(const hal::CameraInfo& camera, algo::Side side, const Settings& settings);
  SheetCalibrator(const hal::CameraInfo& camera, algo::Side side);
  ~SheetCalibrator();

  /// Detects the sheet in one frame and keeps its pose. A frame of the wrong size counts as
  /// seen, without a pose. Returns whether the frame gave a pose.
  bool addFrame(const hal::Frame& frame);
  int framesSeen() const;
  int framesPosed() const;
  /// The mounting from every frame so far (measuredAt and capture left for the caller).
  Mounting result() const;
  /// The printed page, margin_m wider all round, in the image, for every frame that gave a
  /// pose: what a reference of the still scene leaves out (the sheet is taken away).
  std::vector<std::array<algo::Pixel, 4>> sheetOutlines(double margin_m = 0.03) const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

/// `armcap calibrate`: the mounting from a capture of the sheet (a recording directory or an
/// .oni file), every frame used; onFrame(framesSeen) after each frame. Throws
/// std::runtime_error for a capture that cannot be opened or read.
Mounting calibrateRecording(const std::string& capture, algo::Side side,
                            const std::function<void(int)>& onFrame = {});

/// The direction of gravity measured where the camera stands, for a run without a measured
/// mounting.
struct GravityMeasurement {
  std::string source;              ///< "gravity (depth planes)" or "gravity (accelerometer)"
  algo::GravityEstimate estimate;  ///< down, tilt, roll, their uncertainties, the surfaces
};

/// How many frames, and over how long, a capture's gravity is measured from.
inline constexpr int kGravityFrames = 5;
inline constexpr double kGravitySpan_s = 2.0;

/// The gravity of a few frames of one camera (kGravityFrames spread over kGravitySpan_s):
/// the mean of their accelerometer readings when they carry any (Frame::gravity_C, a Kinect
/// v1 through libfreenect), uncertain by their spread and at least the sensor's 1 degree;
/// else the depth planes of those with usable depth (algo::estimateGravity). `span` says
/// where the frames came from, for the reason of a measurement that found nothing.
GravityMeasurement measureGravity(const std::vector<hal::Frame>& frames,
                                  const hal::CameraInfo& camera, const std::string& span);

/// What a run's body_from_camera is.
enum class MountingKind {
  Recording,    ///< the recording's camera.json gave it
  Camera,       ///< the live camera gave it (the simulator knows its own mounting)
  Calibration,  ///< a measured mounting: the calibration sheet (a mounting file)
  Gravity,      ///< gravity measured where the camera stands; yaw the default's
  Default,      ///< the default mounting of the side: assumed
};
/// "recording", "camera", "calibration", "gravity", "default": the `kind` of every output.
const char* mountingKindName(MountingKind kind);

/// Where a run's body_from_camera comes from, in order: the camera's own (a recording's
/// camera.json, or a live camera that knows it, the simulator), a measured mounting
/// (measuredSource names it, "mounting file PATH"), gravity when it was found
/// (gravity->source; the default mounting's yaw kept, algo::bodyFromCameraForGravity), else
/// the default mounting of the side. A usable measured mounting of the other arm's side
/// throws std::invalid_argument (the sheet's arrow, hence B, differs by side).
struct MountingChoice {
  algo::Mat3 bodyFromCamera = algo::kIdentity3;
  MountingKind kind = MountingKind::Default;
  /// Names it: "camera.json", "the camera (sim)", "mounting file PATH", "gravity (depth
  /// planes)", "gravity (accelerometer)", "default mounting (right arm)".
  std::string source;
  /// Kind Gravity: what the measurement pinned (tilt and roll, or only one of them).
  algo::GravityStatus gravity = algo::GravityStatus::NotFound;

  /// A measured mounting (a recording's, or a calibration): not gravity only, not assumed.
  bool calibrated() const {
    return kind == MountingKind::Recording || kind == MountingKind::Calibration;
  }
  /// What every output (report.json, the session's metadata, status, dashboard) says:
  /// mountingStatusText(kind, gravity).
  std::string status() const;
};
MountingChoice chooseMounting(const hal::CameraInfo& camera, const std::optional<Mounting>& measured,
                              const std::string& measuredSource,
                              const std::optional<GravityMeasurement>& gravity, algo::Side side);

/// The one place a mounting's kind becomes words: "calibrated" (Recording: "from the
/// recording (camera.json)"), "mounting given by the camera (not calibrated)", "gravity
/// only: tilt and roll measured, yaw assumed (not calibrated)" (or "tilt measured, roll and
/// yaw assumed", "roll measured, tilt and yaw assumed"), kMountingAssumed.
std::string mountingStatusText(MountingKind kind, algo::GravityStatus gravity);

/// The words every output uses for a run on the default mounting.
inline constexpr const char* kMountingAssumed = "mounting assumed (not calibrated)";

}  // namespace armcap::daemon
