// The paper's scene (Fig. 3) for the simulated Kinect: a seated subject doing the protocol.
//
// The thin adapter between algo (protocol trajectories, forward kinematics) and hal (the
// renderer only knows primitives in the camera frame). Geometry, body frame B of
// algo/kinematics.md (origin at the shoulder marker, X anterior, Y up, Z to the subject's right):
//  - the moving arm: capsules whose surface passes through the elbow marker P4 (axis offset
//    medially by the radius along the elbow axis R_sh Z), a forearm capsule and a flat hand
//    ellipsoid whose back carries the hand marker P5. Marker planes are tangent to those
//    surfaces with normals along the elbow axis, so they turn away from the camera as the
//    arm rotates (theta3) and flexes: genuine detection failures, as in the paper;
//  - the shoulder marker Mk3 on the top of the upper arm at the origin, on the tangent plane
//    of the deltoid, turning with the humerus like the other two;
//  - trunk, head, the other arm, thighs and shanks, a chair, the floor and a wall behind.
// The camera (default mounting): at pelvis height, 1.5 m to the side of the moving arm,
// 0.15 m ahead of the shoulder, tilted up 15 deg (a Kinect's motor allows 27) so that both
// the resting hand and the overhead reach stay in view; tilted otherwise, it stands where an
// installer keeping the whole reach in view puts it (SimMounting::height_m): lower for a
// steeper tilt, higher for a flatter one. Optionally turned about the vertical and rolled
// about its optical axis:
//   right arm: body_from_camera = Ry(-turn) R0 Rx(tilt) Rz(roll), R0 = diag(1, -1, -1)
//   left arm:  body_from_camera = Ry(+turn) R0 Rx(tilt) Rz(-roll), R0 = diag(-1, -1, 1)
// (Rx, Ry, Rz right-handed rotations about x, y, z; Ry about the vertical Y of B), so that a
// left-arm scene is the mirror image of the right-arm one with the same angles.
//
// A calibration capture (algo/calibration.md) is the same room and mounting with the chair
// empty and the calibration sheet standing on its seat: the spec's board (algo/
// calibration_board.h) printed on A4, glued to white card 3 mm thick, its bottom edge on the
// seat, centred across the seat at the subject's hip, printed face to the camera, with the
// hand-placement error of SimSheetPlacement; bad cases for the calibration's verdicts: no
// sheet, a sheet lying flat, two sheets, a cushion hiding the bottom row, a person walking
// through.
#pragma once

#include <armcap/algo/motion.h>
#include <armcap/hal/sim_scene.h>

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace armcap::daemon {

/// Where the Kinect stands relative to the subject's shoulder marker.
struct SimMounting {
  double distance_m = 1.5;  ///< from the shoulder marker, laterally (paper: ~1.5 m)
  double forward_m = 0.15;  ///< ahead of the shoulder marker (body X)
  double tilt_deg = 15;     ///< optical axis above horizontal (Kinect motor: -27..27)
  double turn_deg = 0;      ///< about the vertical: > 0 swings the optical axis towards where
                            ///< the subject faces (+X of B); -30..30
  double roll_deg = 0;      ///< about the optical axis: > 0 lowers the camera's side towards
                            ///< where the subject faces; -15..15
  /// Camera height relative to the shoulder marker. NaN = where an installer puts it for
  /// tilt_deg: the height keeping the protocol's reach (the three markers over the whole
  /// trajectory) where the paper's placement, at the seated subject's pelvis (hip joint,
  /// 0.288 H below the acromion) tilted up 15 deg, has it in the view; at 15 deg the pelvis
  /// height itself, about 0.1 m lower for 20 deg, 0.1 m higher for 10 (camera_in_body_m of
  /// truth_mounting.json says where it is).
  double height_m = algo::kNaN;
};

/// One marker hidden over a time span (the paper's Fig. 5 case).
struct SimOcclusion {
  int markerId = 1;  ///< 0 shoulder, 1 elbow, 2 hand
  double start_s = 0;
  double end_s = 0;
};

/// How the installer stood the calibration sheet on the seat: the placement error.
struct SimSheetPlacement {
  double yaw_deg = 0;    ///< about the vertical: > 0 turns the printed face towards where
                         ///< the subject faces (+X of B); -30..30
  double lean_deg = 0;   ///< about its bottom edge: > 0 leans its top away from the camera;
                         ///< -15..15
  double forward_m = 0;  ///< its centre ahead of the hip (+X of B); -0.15..0.15
  double lateral_m = 0;  ///< towards the camera from the middle of the seat; -0.15..0.15
  bool flat = false;     ///< lying printed face up on the seat (top edge towards the camera)
};

/// A calibration capture: the empty chair with sheets on its seat.
struct SimCalibrationSettings {
  /// Usually one; none or two for the bad cases. A second sheet stands beside the first,
  /// 0.23 m further forward (it still stands on the seat).
  std::vector<SimSheetPlacement> sheets{SimSheetPlacement{}};
  bool cushion = false;     ///< a cushion on the seat in front of the sheet hides its bottom row
  bool walker = false;      ///< a person walks between camera and chair, mid-capture
  double duration_s = 3.0;  ///< one pass (the walker crosses in its middle half)
};

struct ProtocolSceneSettings {
  int subject = 1;  ///< >= 1: reproducible anthropometry (algo::makeSubject)
  algo::Side side = algo::Side::Right;
  algo::ProtocolParams protocol;  ///< trial and seed vary timing and targets
  SimMounting mounting;
  std::vector<SimOcclusion> occlusions;
  double markerSide_m = 0.05;  ///< printed size (hal/recording.md: 50 mm)
  /// false: bodyFromCamera() says nothing (camera.json without body_from_camera, as from a
  /// live camera); the truth stays available in rotationBodyFromCamera().
  bool publishMounting = true;
  /// Set: a calibration capture (no subject in the chair, the sheets on its seat).
  std::optional<SimCalibrationSettings> calibration;
};

/// Where a calibration sheet's board really is: p_C = cameraFromBoard p_S + boardOrigin
/// (OpenCV's rvec/tvec convention), camera frame, metres.
struct SimSheetTruth {
  SimSheetPlacement placement;
  algo::Mat3 cameraFromBoard{};  ///< row-major
  algo::Vec3 boardOrigin;        ///< S's origin (marker 10's top-left corner) in the camera frame
};

/// Ground truth of one instant: the angles and the markers in the camera frame.
struct SimTruth {
  double time_s = 0;
  algo::JointAngles theta{};      ///< radians
  algo::Vec3 shoulder;            ///< marker id 0 (Mk3), camera frame, metres
  algo::Vec3 elbow;               ///< marker id 1 (Mk1)
  algo::Vec3 hand;                ///< marker id 2 (Mk2)
  std::array<bool, 3> covered{};  ///< whether an occlusion hides marker 0, 1, 2
};

/// Throws std::invalid_argument for an invalid subject or trial, a tilt beyond 27 deg, a
/// turn, roll or sheet placement out of its range, a distance under 0.6 m, an occlusion of
/// an unknown marker or more than two sheets.
class ProtocolScene final : public hal::SimScene {
 public:
  explicit ProtocolScene(const ProtocolSceneSettings& settings);

  hal::SimSnapshot snapshotAt(double time_s) const override;
  double duration_s() const override;
  std::optional<std::array<double, 9>> bodyFromCamera() const override;

  /// The arm's truth (a calibration capture has no subject in view: do not use it there).
  SimTruth truthAt(double time_s) const;
  bool isCalibrationCapture() const { return settings_.calibration.has_value(); }
  /// The sheets of a calibration capture, in the order of settings().calibration->sheets.
  const std::vector<SimSheetTruth>& sheets() const { return sheets_; }
  const algo::SubjectBody& subject() const { return subject_; }
  const algo::ProtocolTrajectory& trajectory() const { return trajectory_; }
  const ProtocolSceneSettings& settings() const { return settings_; }
  /// Camera frame -> body frame rotation p_B = R_BC p_C (row-major) and camera centre in B.
  const algo::Mat3& rotationBodyFromCamera() const { return bodyFromCamera_; }
  const algo::Vec3& cameraCentreInBody() const { return cameraCentre_; }

 private:
  algo::Vec3 toCamera(algo::Vec3 bodyRightArm) const;  // mirrors Z for a left arm first
  hal::SimVec3 toCameraDirection(algo::Vec3 bodyRightArm) const;
  algo::Vec3 bodyToCamera(algo::Vec3 body) const;  // B itself, no mirroring
  // Primitives from right-arm body coordinates (axes along B's).
  hal::SimVec3 vec(algo::Vec3 bodyRightArm) const;
  std::array<hal::SimVec3, 3> bodyAxes() const;  // X, Y, Z of B
  hal::SimBox box(algo::Vec3 centre, algo::Vec3 half, hal::SimColour colour) const;
  hal::SimEllipsoid ellipsoid(algo::Vec3 centre, algo::Vec3 semi, hal::SimColour colour) const;
  void addSheet(const SimSheetPlacement& placement, double forwardShift_m);
  void addPerson();
  void addWalker(hal::SimSnapshot& snapshot, double time_s) const;

  ProtocolSceneSettings settings_;
  algo::SubjectBody subject_;
  algo::ProtocolTrajectory trajectory_;
  algo::Mat3 bodyFromCamera_{};
  algo::Vec3 cameraCentre_;
  std::array<std::vector<uint8_t>, 3> markerCells_;
  std::vector<SimSheetTruth> sheets_;
  hal::SimSnapshot still_;  // everything but the moving arm, camera frame
};

/// "shoulder", "elbow", "hand" (or 0, 1, 2) -> marker id; -1 if unknown.
int markerIdFromName(const std::string& name);

}  // namespace armcap::daemon
