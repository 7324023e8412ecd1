// Synthetic marker video: affine-warped ArUco textures, blur, noise, known corners.
#include "synthetic_scene.h"

#include <opencv2/imgproc.hpp>

#include <cmath>

namespace armcap::test {

namespace {
constexpr int kPixelsPerCell = 8;
}

SyntheticScene::SyntheticScene(const algo::MarkerSet& markers, const SceneParams& params)
    : params_(params), rng_(params.seed) {
  cv::theRNG().state = params.seed;  // cv::randn below draws from it
  const std::array<int, 3> ids = {markers.shoulderId, markers.elbowId, markers.handId};
  for (int i = 0; i < 3; ++i) {
    const int markerCells = algo::dictionaryMarkerBits(markers.dictionary) + 2;
    cells_ = markerCells + 2;
    const int side = markerCells * kPixelsPerCell;
    const std::vector<uint8_t> image = algo::drawMarkerImage(markers.dictionary, ids[i], side);
    cv::Mat texture(cells_ * kPixelsPerCell, cells_ * kPixelsPerCell, CV_8UC1, cv::Scalar(235));
    cv::Mat(side, side, CV_8UC1, const_cast<uint8_t*>(image.data()))
        .copyTo(texture(cv::Rect(kPixelsPerCell, kPixelsPerCell, side, side)));
    // Printed black is not 0 nor paper 255 under room light.
    texture.convertTo(texture, CV_8UC1, 0.8, 25);
    cv::cvtColor(texture, textures_[i], cv::COLOR_GRAY2BGR);
  }
  // A static background of soft blobs and edges (clothes, furniture).
  background_.create(params.height, params.width, CV_8UC3);
  background_.setTo(cv::Scalar(110, 120, 130));
  std::uniform_int_distribution<int> x(0, params.width), y(0, params.height), c(40, 200), r(10, 80);
  for (int k = 0; k < 60; ++k)
    cv::circle(background_, {x(rng_), y(rng_)}, r(rng_), cv::Scalar(c(rng_), c(rng_), c(rng_)),
               cv::FILLED, cv::LINE_AA);
  cv::GaussianBlur(background_, background_, cv::Size(), 3.0);
}

MarkerPose2D SyntheticScene::pathPose(int marker, int frame, double maxSpeed_px,
                                      double maxTilt_rad) {
  // Amplitudes A and angular rates w with A * w = the wanted peak speed.
  const double t = frame;
  const double w1 = 0.035 + 0.011 * marker, w2 = 0.027 + 0.007 * marker;
  const double ampU = std::min(200.0, maxSpeed_px / w1), ampV = std::min(150.0, maxSpeed_px / w2);
  MarkerPose2D p;
  p.centreU_px = 320 + (marker - 1) * 60 + ampU * 0.6 * std::sin(w1 * t + marker);
  p.centreV_px = 240 + ampV * 0.6 * std::sin(w2 * t + 2.0 * marker);
  p.side_px = 18.5 + 3.5 * std::sin(0.013 * t + marker);
  p.angle_rad = 0.7 * std::sin(0.02 * t + 0.5 * marker);
  p.tilt_rad = maxTilt_rad * 0.5 * (1 + std::sin(0.017 * t + 1.3 * marker));
  p.tiltAxis_rad = 0.9 * marker + 0.01 * t;
  return p;
}

void SyntheticScene::render(const std::array<MarkerPose2D, 3>& poses, cv::Mat& bgr,
                            std::array<algo::MarkerQuad, 3>& truth) {
  background_.copyTo(bgr);
  const double texCentre = (cells_ * kPixelsPerCell - 1) / 2.0;
  const double blackHalf = (cells_ - 2) * kPixelsPerCell / 2.0;  // black square half side
  for (int i = 0; i < 3; ++i) {
    const MarkerPose2D& p = poses[i];
    const double k = p.side_px / (2 * blackHalf);
    // Image = A (texture - centre) + centre_image, A = R(axis) diag(cos tilt, 1) R(-axis) R(angle)
    // k
    const cv::Matx22d rot(std::cos(p.angle_rad), -std::sin(p.angle_rad), std::sin(p.angle_rad),
                          std::cos(p.angle_rad));
    const cv::Matx22d axis(std::cos(p.tiltAxis_rad), -std::sin(p.tiltAxis_rad),
                           std::sin(p.tiltAxis_rad), std::cos(p.tiltAxis_rad));
    const cv::Matx22d squash(std::cos(p.tilt_rad), 0, 0, 1);
    const cv::Matx22d a = axis * squash * axis.t() * rot * k;
    const cv::Vec2d centre(p.centreU_px, p.centreV_px);
    const cv::Vec2d offset = centre - a * cv::Vec2d(texCentre, texCentre);
    const double corners[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
    for (int c = 0; c < 4; ++c) {
      // The black square's outline lies on texture pixel edges, half a pixel off centres.
      const cv::Vec2d tex(texCentre + corners[c][0] * blackHalf,
                          texCentre + corners[c][1] * blackHalf);
      const cv::Vec2d img = a * tex + offset;
      truth[i][c] = {img[0], img[1]};
    }
    if (!p.visible) continue;
    // Anti-alias: blur the texture to the output's sampling rate before the linear warp.
    cv::Mat smooth;
    cv::GaussianBlur(textures_[i], smooth, cv::Size(), 0.45 / k);
    const cv::Matx23d warp(a(0, 0), a(0, 1), offset[0], a(1, 0), a(1, 1), offset[1]);
    cv::warpAffine(smooth, bgr, warp, bgr.size(), cv::INTER_LINEAR, cv::BORDER_TRANSPARENT);
  }
  if (params_.blurSigma_px > 0) cv::GaussianBlur(bgr, bgr, cv::Size(), params_.blurSigma_px);
  if (params_.noiseSigma > 0) {
    cv::Mat noise(bgr.size(), CV_16SC3);
    cv::randn(noise, 0, params_.noiseSigma);
    cv::Mat tmp;
    bgr.convertTo(tmp, CV_16SC3);
    tmp += noise;
    tmp.convertTo(bgr, CV_8UC3);
  }
}

}  // namespace armcap::test
