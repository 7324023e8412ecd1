// Has the camera rotated since calibration? The static scene's depth, kept at calibration as
// a reference, against a few frames taken now (algo/calibration.md, "camera moved").
//
// Depth images are reduced to grids of cells (the median of step x step pixels), and several
// images of a still camera to one grid (the median over the images per cell; a cell whose
// depth wanders between images, someone walking, is dropped). The rotation between the
// reference and the current grid is found about the camera's own centre (a knocked camera
// turns on its mount; a few millimetres of shift are nothing against metres of range):
//   1. a coarse search over tilt and yaw by a truncated depth difference, so that knocks
//      beyond the basin of step 2 are found too;
//   2. point-to-plane alignment (projective association, Gauss-Newton on the three angles)
//      with Tukey weights whose scale shrinks to the depth noise: what does not fit the
//      reference (a person in the chair or walking past, a chair moved, the sheet taken
//      away) gets weight 0 instead of pulling the estimate. It starts from several rolls
//      about the optical axis and keeps the end with the lowest truncated cost: the roll is
//      the least pinned axis, and one start stays near where it began.
// The estimate counts as measured when enough of the scene agrees with the reference and
// the fit's formal uncertainty (inflated for the correlated noise of neighbouring cells) is
// below the limit. Known limit: the roll about the optical axis rests on the edges of what
// stands in front of the wall (a chair); where the patient hides most of it, a knock that
// only rolls the camera reads low (3 deg as 1.8 in tests/pipeline/
// test_camera_motion_scenes.cpp), while the formal uncertainty does not show it. The
// appliance therefore also compares gravity with the calibration's where it is measured
// (an accelerometer; the depth planes where a floor shows): algo/calibration.md.
#pragma once

#include <armcap/algo/image.h>
#include <armcap/algo/types.h>

#include <array>
#include <string>
#include <vector>

namespace armcap::algo {

/// A depth image reduced to cells: cell (u, v) is the median of the pixels
/// [u step, (u + 1) step) x [v step, (v + 1) step) that have depth; NaN for none.
struct DepthGrid {
  int width = 0;
  int height = 0;
  int step_px = 1;               ///< pixels per cell along each axis
  PinholeIntrinsics intrinsics;  ///< of the grid (cell units): fx / step, ...
  std::vector<float> depth_m;    ///< width x height, row-major, NaN = no depth

  bool empty() const { return width <= 0 || height <= 0; }
  float at(int u, int v) const { return depth_m[static_cast<size_t>(v) * width + u]; }
};

/// An image polygon (pixels of the full image) with four corners in order.
using ImageQuad = std::array<Pixel, 4>;

/// Settings of the grids and of estimateCameraRotation(). Angles in degrees, lengths in
/// metres.
struct CameraMotionParams {
  int step_px = 4;          ///< 640 x 480 -> 160 x 120 cells
  double minDepth_m = 0.5;  ///< depth outside [min, max] is ignored (Kinect v1 range)
  double maxDepth_m = 4.5;
  /// Several images to one grid: a cell needs depth in this share of them, and its depths
  /// within spreadPerMetre2 x z^2 (median absolute deviation; at least minSpread_m) of
  /// their median: what moves is not background.
  double minImageFraction = 0.6;
  double spreadPerMetre2 = 0.004;
  double minSpread_m = 0.01;
  /// Reference normals from neighbouring cells; cells next to a jump deeper than this
  /// share of their depth (plus 2 cm) get none and are not matched against.
  double jumpFraction = 0.03;
  /// The coarse search: tilt and yaw within +-searchRange_deg in steps of searchStep_deg;
  /// the alignment then starts from its best turned about the optical axis by every roll
  /// within +-searchRoll_deg in steps of searchRollStep_deg.
  double searchRange_deg = 15;
  double searchStep_deg = 1.5;
  double searchRoll_deg = 6;
  double searchRollStep_deg = 1.5;
  /// Tukey scale of the alignment: starts at startScale_m and shrinks by scaleShrink per
  /// iteration to the noise floor max(minScale_m, noiseScalePerMetre2 z^2) of each point
  /// (Kinect v1 quantisation: 18 mm steps at 2.5 m).
  double startScale_m = 0.2;
  double scaleShrink = 0.7;
  double minScale_m = 0.025;
  double noiseScalePerMetre2 = 0.006;
  int maxIterations = 40;
  /// Measured when at least minInliers cells and minInlierFraction of the current cells
  /// with depth agree with the reference (within the noise floor), and every axis's
  /// 1-sigma uncertainty is at most maxUncertainty_deg. Neighbouring cells' noise is
  /// correlated (the Kinect's 9x9 window, its quantisation steps): the formal uncertainty
  /// is multiplied by uncertaintyInflation.
  int minInliers = 400;
  double minInlierFraction = 0.3;
  double maxUncertainty_deg = 0.4;
  double uncertaintyInflation = 4;
};

/// The camera's rotation now against the reference.
struct CameraRotation {
  bool measured = false;
  /// p_ref = R p_now, row-major: the camera axes now, in the reference camera's frame, are
  /// its columns. Identity when not measured.
  Mat3 referenceFromCurrent = kIdentity3;
  double angle_deg = kNaN;  ///< the rotation's angle (about whatever axis)
  /// The same rotation as R = Ry(yaw) Rx(tilt) Rz(roll) (right-handed, camera axes x right,
  /// y down, z forward): tilt > 0 optical axis up, roll > 0 the camera's +x side down, yaw
  /// > 0 optical axis towards +x.
  double tilt_deg = kNaN;
  double roll_deg = kNaN;
  double yaw_deg = kNaN;
  double uncertainty_deg = kNaN;  ///< 1 sigma of the worst-pinned axis (inflated)
  int cells = 0;                  ///< current cells with depth
  int inliers = 0;                ///< of them, those that agree with the reference
  double inlierFraction = 0;
  double residualRms_m = kNaN;  ///< of the inliers, point to plane
  std::string reason;           ///< one line: what was measured, or why not
};

/// Reduces one depth image (registered to the colour image of intrinsics) to a grid.
/// Throws std::invalid_argument for an empty view, a non-positive depth factor, focal
/// length or step.
DepthGrid depthGrid(const DepthView& depth, const PinholeIntrinsics& intrinsics,
                    const CameraMotionParams& params = {});

/// Several grids of a still camera (same size) to one: per cell the median over the grids
/// where it is steady (minImageFraction, spread); cells whose centre lies inside one of
/// excluded (full-image pixels: the calibration sheet) are NaN. Throws
/// std::invalid_argument for no grid or grids of different sizes.
DepthGrid medianGrid(const std::vector<DepthGrid>& grids,
                     const std::vector<ImageQuad>& excluded = {},
                     const CameraMotionParams& params = {});

/// The rotation of the camera that took current against the one that took reference (both
/// from medianGrid or depthGrid, same size and intrinsics). Never throws for a scene that
/// does not fit: measured false with the reason. Throws std::invalid_argument for grids of
/// different sizes. Pure; thread-safe.
CameraRotation estimateCameraRotation(const DepthGrid& reference, const DepthGrid& current,
                                      const CameraMotionParams& params = {});

/// R = Ry(yaw) Rx(tilt) Rz(roll) of CameraRotation, degrees in, row-major out.
Mat3 cameraRotationFromAngles(double tilt_deg, double roll_deg, double yaw_deg);

}  // namespace armcap::algo
