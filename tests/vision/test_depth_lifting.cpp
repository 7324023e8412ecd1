// Depth lifting on simulated Kinect depth: the paper's centre/3x3 rule against the robust
// plane and the median over the quad, with black-ink dropouts, edge pixels and noise.
#include <armcap/algo/depth_lifting.h>
#include <armcap/algo/markers.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <vector>

namespace armcap {
namespace {

using algo::Vec3;

const algo::PinholeIntrinsics kIntrinsics{525.0, 525.0, 319.5, 239.5};

Vec3 add(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
Vec3 scale(Vec3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
double distance(Vec3 a, Vec3 b) {
  return std::sqrt(dot(add(a, scale(b, -1)), add(a, scale(b, -1))));
}

algo::Pixel project(Vec3 p) {
  return {kIntrinsics.fx * p.x / p.z + kIntrinsics.cx, kIntrinsics.fy * p.y / p.z + kIntrinsics.cy};
}

// A flat 50 mm marker with a 10 mm white margin on an 90 mm arm patch, 2.5 m background.
struct DepthScene {
  Vec3 centre;        // marker centre, camera frame, m
  Vec3 axisS, axisT;  // unit vectors along the marker's sides
  bool kinectNoise = true;
  double blackDropout = 0.7;    // probability that a black-ink pixel has no depth
  double randomDropout = 0.02;  // anywhere
  bool mixedEdges = true;       // the patch outline mixes foreground and background
};

struct Rendered {
  std::vector<uint16_t> depth;
  algo::MarkerQuad quad;
  algo::DepthView view;
};

Rendered render(const DepthScene& s, std::mt19937& rng) {
  static const std::vector<uint8_t> marker = algo::drawMarkerImage(algo::MarkerDictionary{}, 1, 60);
  const int w = 640, h = 480;
  const double depthFactor = 1000;
  Rendered r;
  r.depth.assign(w * h, 0);
  const Vec3 normal{s.axisS.y * s.axisT.z - s.axisS.z * s.axisT.y,
                    s.axisS.z * s.axisT.x - s.axisS.x * s.axisT.z,
                    s.axisS.x * s.axisT.y - s.axisS.y * s.axisT.x};
  std::normal_distribution<double> unit(0, 1);
  std::uniform_real_distribution<double> uniform(0, 1);
  // Only the neighbourhood of the marker matters: the rest of the image stays empty.
  const algo::Pixel c = project(s.centre);
  const int reach = static_cast<int>(0.09 * kIntrinsics.fx / s.centre.z) + 4;
  for (int v = std::max(0, int(c.v) - reach); v < std::min(h, int(c.v) + reach); ++v)
    for (int u = std::max(0, int(c.u) - reach); u < std::min(w, int(c.u) + reach); ++u) {
      const Vec3 ray{(u - kIntrinsics.cx) / kIntrinsics.fx, (v - kIntrinsics.cy) / kIntrinsics.fy,
                     1};
      const double t = dot(s.centre, normal) / dot(ray, normal);  // ray-plane, z = t
      const Vec3 p = scale(ray, t);
      const Vec3 rel = add(p, scale(s.centre, -1));
      const double a = dot(rel, s.axisS), b = dot(rel, s.axisT);
      double z = 2.5;
      bool black = false;
      const double halfPatch = 0.045;
      if (t > 0 && std::abs(a) < halfPatch && std::abs(b) < halfPatch) {
        z = t;
        const bool edge = std::abs(a) > halfPatch - 0.004 || std::abs(b) > halfPatch - 0.004;
        if (s.mixedEdges && edge && uniform(rng) < 0.5) z = uniform(rng) < 0.5 ? 2.5 : 0;
        if (std::abs(a) < 0.025 && std::abs(b) < 0.025) {
          const int col = std::min(59, static_cast<int>((a + 0.025) / 0.05 * 60));
          const int row = std::min(59, static_cast<int>((b + 0.025) / 0.05 * 60));
          black = marker[row * 60 + col] < 128;
        }
      }
      if (black && uniform(rng) < s.blackDropout) z = 0;
      if (uniform(rng) < s.randomDropout) z = 0;
      if (z > 0 && s.kinectNoise) {
        // Kinect v1 (Khoshelham & Elberink 2012): random error 1.425e-3 z^2, depth
        // resolution (1/8 disparity) 2.85e-3 z^2.
        z += 1.425e-3 * z * z * unit(rng);
        const double step = 2.85e-3 * z * z;
        z = std::round(z / step) * step;
      }
      r.depth[v * w + u] = static_cast<uint16_t>(std::lround(z * depthFactor));
    }
  const double corners[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
  for (int k = 0; k < 4; ++k)
    r.quad[k] = project(add(s.centre, add(scale(s.axisS, 0.025 * corners[k][0]),
                                          scale(s.axisT, 0.025 * corners[k][1]))));
  r.view = {w, h, 2 * w, r.depth.data(), depthFactor};
  return r;
}

// Marker poses: 1.2-2.0 m, tilted 0-60 degrees about a vertical and a horizontal axis.
DepthScene scenePose(int k, std::mt19937& rng) {
  std::uniform_real_distribution<double> zr(1.2, 2.0), xr(-0.3, 0.3), tilt(0, 1.05),
      spin(-0.5, 0.5);
  DepthScene s;
  s.centre = {xr(rng), xr(rng), zr(rng)};
  const double a = tilt(rng) * (k % 2 ? 1 : -1), b = spin(rng);
  // Face the camera (-z normal), then tilt about y by a and about x by b.
  s.axisS = {std::cos(a), 0, std::sin(a)};
  s.axisT = {-std::sin(a) * std::sin(b), std::cos(b), std::cos(a) * std::sin(b)};
  return s;
}

struct MethodScore {
  double rms_m = 0;
  double missing = 0;
};

MethodScore score(algo::DepthSampling sampling, int trials, uint32_t seed) {
  std::mt19937 rng(seed);
  algo::DepthLiftParams params;
  params.sampling = sampling;
  double sum2 = 0;
  int found = 0, missing = 0;
  for (int k = 0; k < trials; ++k) {
    const DepthScene s = scenePose(k, rng);
    const Rendered r = render(s, rng);
    const algo::LiftedMarker m = algo::liftMarker(r.view, r.quad, kIntrinsics, params);
    if (!m.valid()) {
      ++missing;
      continue;
    }
    sum2 += std::pow(distance(m.camera_m, s.centre), 2);
    ++found;
  }
  return {std::sqrt(sum2 / std::max(1, found)), double(missing) / trials};
}

TEST(DepthLifting, RobustPlaneBeatsThePaperCentreRuleOnKinectLikeDepth) {
  const int trials = 150;
  const MethodScore paper = score(algo::DepthSampling::PaperCentre3x3, trials, 7);
  const MethodScore plane = score(algo::DepthSampling::RobustPlane, trials, 7);
  const MethodScore median = score(algo::DepthSampling::QuadMedian, trials, 7);
  std::printf(
      "3D centre error RMS over %d poses: paper %.1f mm (%.0f%% missing), plane %.1f mm "
      "(%.0f%% missing), median %.1f mm (%.0f%% missing)\n",
      trials, 1e3 * paper.rms_m, 100 * paper.missing, 1e3 * plane.rms_m, 100 * plane.missing,
      1e3 * median.rms_m, 100 * median.missing);
  EXPECT_EQ(plane.missing, 0.0);
  EXPECT_LT(plane.rms_m, 0.6 * paper.rms_m);
  EXPECT_LT(plane.rms_m, 0.0025);
  EXPECT_LE(plane.rms_m, median.rms_m * 1.05);
  // Measured: paper 3.9 mm, plane 0.6 mm, median 1.1 mm.
}

TEST(DepthLifting, NoiselessPlaneIsExact) {
  std::mt19937 rng(3);
  for (int k = 0; k < 10; ++k) {
    DepthScene s = scenePose(k, rng);
    s.kinectNoise = false;
    s.blackDropout = 0;
    s.randomDropout = 0;
    s.mixedEdges = false;
    const Rendered r = render(s, rng);
    const algo::LiftedMarker m = algo::liftMarker(r.view, r.quad, kIntrinsics);
    ASSERT_TRUE(m.valid());
    // Only the millimetre rounding of the depth PNG remains.
    EXPECT_LT(distance(m.camera_m, s.centre), 0.0006) << "pose " << k;
    EXPECT_GT(m.samplesUsed, 60);
  }
}

TEST(DepthLifting, BackProjectionAndBodyFrameFollowKinematicsMd) {
  const Vec3 p = algo::backProject({419.5, 139.5}, 2.0, kIntrinsics);
  EXPECT_NEAR(p.x, 100 * 2.0 / 525, 1e-12);
  EXPECT_NEAR(p.y, -100 * 2.0 / 525, 1e-12);
  EXPECT_EQ(p.z, 2.0);

  // Right arm: camera x = anterior, camera y = down, camera z = towards the subject's left.
  const std::array<Vec3, 3> camera = {Vec3{0.1, 0.2, 1.5}, Vec3{0.1, 0.5, 1.5},
                                      Vec3{0.4, 0.5, 1.4}};
  const auto right =
      algo::toBodyRelativeToShoulder(algo::defaultBodyFromCamera(algo::Side::Right), camera);
  EXPECT_NEAR(right[0].x, 0, 1e-12);
  EXPECT_NEAR(right[1].y, -0.3, 1e-12);  // elbow below the shoulder
  EXPECT_NEAR(right[2].x, 0.3, 1e-12);   // hand forward
  EXPECT_NEAR(right[2].z, 0.1, 1e-12);   // nearer the camera = towards the subject's right
  const auto left =
      algo::toBodyRelativeToShoulder(algo::defaultBodyFromCamera(algo::Side::Left), camera);
  EXPECT_NEAR(left[2].x, -0.3, 1e-12);  // the subject faces image-left
  EXPECT_NEAR(left[2].z, -0.1, 1e-12);

  const std::array<Vec3, 3> noShoulder = {algo::kMissingVec3, camera[1], camera[2]};
  const auto missing = algo::toBodyRelativeToShoulder(algo::kIdentity3, noShoulder);
  EXPECT_TRUE(algo::isMissing(missing[1]));
}

TEST(DepthLifting, NoDepthIsMissingAndBadViewsThrow) {
  std::vector<uint16_t> zeros(640 * 480, 0);
  const algo::DepthView view{640, 480, 1280, zeros.data(), 1000};
  const algo::MarkerQuad quad = {algo::Pixel{300, 200}, {320, 200}, {320, 220}, {300, 220}};
  for (auto sampling : {algo::DepthSampling::PaperCentre3x3, algo::DepthSampling::RobustPlane,
                        algo::DepthSampling::QuadMedian}) {
    algo::DepthLiftParams p;
    p.sampling = sampling;
    EXPECT_FALSE(algo::liftMarker(view, quad, kIntrinsics, p).valid());
  }
  EXPECT_THROW(algo::liftMarker(algo::DepthView{}, quad, kIntrinsics), std::invalid_argument);
  algo::DepthView badFactor = view;
  badFactor.depthFactor = 0;
  EXPECT_THROW(algo::liftMarker(badFactor, quad, kIntrinsics), std::invalid_argument);
  EXPECT_THROW(algo::depthSamplingFromString("centre"), std::invalid_argument);
  EXPECT_EQ(algo::depthSamplingFromString("paper"), algo::DepthSampling::PaperCentre3x3);
}

}  // namespace
}  // namespace armcap
