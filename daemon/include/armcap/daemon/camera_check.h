// "Camera moved" on the appliance: the still scene kept at a good calibration, its file in
// the state folder, and the depth grids a capture takes for it
// (armcap/algo/camera_motion.h).
#pragma once

#include <armcap/algo/camera_motion.h>
#include <armcap/daemon/mounting.h>
#include <armcap/hal/frame.h>

#include <optional>
#include <string>

namespace armcap::daemon {

/// The reference a later check compares the camera against: the median depth grid of the
/// calibration capture with the sheet (and whatever moved during it) left out.
struct SceneReference {
  algo::DepthGrid depth;
  std::string measuredAt;  ///< ISO 8601 UTC, the calibration's
  int frames = 0;          ///< depth images it is the median of (0: no depth reference)
  /// Gravity in the camera at calibration (measureGravity over the capture: the
  /// accelerometer when the frames carried it, else the depth planes); none when not found.
  std::optional<GravityMeasurement> gravity;
};

/// How far gravity turned in the camera between the reference's measurement and one now:
/// tilt and roll changes on the axes both measured (gravity says nothing about yaw). Only
/// measurements of the same source compare (an accelerometer's bias is not a depth
/// plane's), each axis only when both are within kGravityCompareUncertainty_deg.
struct GravityChange {
  bool measured = false;
  double tilt_deg = algo::kNaN;   ///< now minus reference; NaN when not compared
  double roll_deg = algo::kNaN;
  double angle_deg = algo::kNaN;  ///< hypot of the compared axes
  std::string reason;             ///< one line
};
inline constexpr double kGravityCompareUncertainty_deg = 1.0;
GravityChange compareGravity(const GravityMeasurement& reference, const GravityMeasurement& now);

/// The file (STATE_DIR/scene-reference.json), JSON:
///   {"format": "armcap-scene-reference", "version": 1, "measured_at", "frames", "width",
///    "height", "step_px", "fx", "fy", "cx", "cy" (the grid's intrinsics, cells),
///    "depth_mm": [width x height integers, row-major, 0 = no depth],
///    "gravity": {"source", "status", "down": [3], "tilt_deg", "roll_deg",
///                "tilt_uncertainty_deg", "roll_uncertainty_deg"} or null (absent: null)}
/// Written atomically; throws std::runtime_error naming the path.
void writeSceneReference(const std::string& path, const SceneReference& reference);
/// Throws std::runtime_error "<path>: <problem>" for a missing, foreign or inconsistent file.
SceneReference readSceneReference(const std::string& path);

/// A frame's depth as a grid (NaN grid, width 0, for a frame without depth or of the wrong
/// size for camera).
algo::DepthGrid frameDepthGrid(const hal::Frame& frame, const hal::CameraInfo& camera);

}  // namespace armcap::daemon
