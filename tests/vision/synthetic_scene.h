// Synthetic video of the three markers for tests and benchmarks: known corners, Kinect-like
// blur and noise, small markers (about 17 px at 1.5 m on a 640x480 camera).
#pragma once

#include <armcap/algo/markers.h>

#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <random>
#include <vector>

namespace armcap::test {

/// Where one marker appears in the image (an affine view of the flat marker).
struct MarkerPose2D {
  double centreU_px = 320;
  double centreV_px = 240;
  double side_px = 17;      ///< side of the black square seen face-on
  double angle_rad = 0;     ///< in-plane rotation
  double tilt_rad = 0;      ///< out-of-plane rotation: foreshortening by cos(tilt)
  double tiltAxis_rad = 0;  ///< image direction of the foreshortening
  bool visible = true;      ///< false: not drawn (occluded)
};

struct SceneParams {
  int width = 640;
  int height = 480;
  double blurSigma_px = 0.8;  ///< optics and demosaicing
  double noiseSigma = 3.0;    ///< grey levels, per pixel and frame
  uint32_t seed = 1;
};

/// Renders frames of the three markers of a MarkerSet over a static textured background.
class SyntheticScene {
 public:
  SyntheticScene(const algo::MarkerSet& markers, const SceneParams& params);

  /// Renders one BGR frame; truth receives the black square's corners (ArUco order) and
  /// centres, in pixels (OpenCV pixel-centre convention).
  void render(const std::array<MarkerPose2D, 3>& poses, cv::Mat& bgr,
              std::array<algo::MarkerQuad, 3>& truth);

  /// A smooth path for marker i at frame t (Lissajous, speeds up to ~maxSpeed_px a frame,
  /// sizes 15-22 px, in-plane angles +-40 deg, tilts up to maxTilt_rad).
  static MarkerPose2D pathPose(int marker, int frame, double maxSpeed_px, double maxTilt_rad);

 private:
  SceneParams params_;
  cv::Mat background_;
  std::array<cv::Mat, 3> textures_;  // marker with a one-cell white margin, 8 px per cell
  int cells_ = 0;                    // cells across the texture (bits + 2 border + 2 margin)
  std::mt19937 rng_;
};

}  // namespace armcap::test
