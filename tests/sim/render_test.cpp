// hal_sim: the ray caster's geometry, each Kinect flaw against its model, timing, repeatability.
#include <armcap/hal/camera_sim.h>
#include <armcap/hal/sim_scene.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <set>
#include <tuple>

namespace {

using namespace armcap::hal;

// A camera with its principal point on a pixel centre, so that pixel (320, 240) looks
// straight down the optical axis.
Intrinsics axisCamera() {
  Intrinsics k;
  k.cx = 320;
  k.cy = 240;
  return k;
}

class StillScene : public SimScene {
 public:
  explicit StillScene(SimSnapshot s) : snapshot_(std::move(s)) {}
  SimSnapshot snapshotAt(double) const override { return snapshot_; }
  double duration_s() const override { return 2.0; }

 private:
  SimSnapshot snapshot_;
};

SimPlane wallAt(double z_m) { return {{0, 0, z_m}, {0, 0, -1}, {0.6, 0.6, 0.6}, 0}; }

uint16_t depthAt(const Frame& f, int u, int v) {
  return f.depth[static_cast<size_t>(v) * f.width + u];
}

SimEffects only(void (*enable)(SimEffects&)) {
  SimEffects e = SimEffects::ideal();
  enable(e);
  return e;
}

TEST(SimRender, IdealDepthIsZAlongTheOpticalAxisOfEachPrimitive) {
  SimSnapshot s;
  s.planes.push_back(wallAt(2.0));
  SimEllipsoid ball;
  ball.centre = {0, 0, 1.0};
  ball.semiAxes_m = {0.2, 0.2, 0.2};
  s.ellipsoids.push_back(ball);
  SimBox box;
  box.centre = {0.3, 0.0, 1.5};
  box.halfSize_m = {0.05, 0.05, 0.1};
  s.boxes.push_back(box);
  SimCapsule arm{{-0.5, -0.2, 1.2}, {-0.5, 0.2, 1.2}, 0.05, {}};
  s.capsules.push_back(arm);
  StillScene scene(s);
  SimRenderer renderer(axisCamera(), SimEffects::ideal(), 1);
  Frame f;
  renderer.render(scene, 0, 0.0, f);
  ASSERT_EQ(f.width, 640);
  ASSERT_EQ(f.depth.size(), 640u * 480u);
  EXPECT_EQ(depthAt(f, 320, 240), 800);  // sphere front
  EXPECT_EQ(depthAt(f, 5, 5), 2000);     // the wall: z, not the length of the ray
  // Box front face z = 1.4 at x = 0.3: u = 320 + 525 * 0.3 / 1.4 = 432.5.
  EXPECT_EQ(depthAt(f, 432, 240), 1400);
  // Capsule axis at z = 1.2, x = -0.5: nearest surface 1.15 m at u = 320 - 525*0.5/1.15.
  const int uArm = static_cast<int>(std::lround(320 - 525 * 0.5 / 1.15));
  EXPECT_NEAR(depthAt(f, uArm, 240), 1150, 2);
  // The capsule's end caps: just beyond y = +0.2 there is still arm, beyond 0.25 wall.
  EXPECT_NEAR(depthAt(f, uArm, 240 + static_cast<int>(525 * 0.22 / 1.2)), 1170, 25);
  EXPECT_EQ(depthAt(f, uArm, 240 + static_cast<int>(525 * 0.27 / 1.2)), 2000);
}

TEST(SimRender, QuantisationStepIsTheKinectsEighthPixelDisparity) {
  // A wall slanting from 0.8 m to 1.3 m across the image: every depth value that occurs is
  // one disparity level; neighbouring levels near 1 m are z^2 / (8 f b) = 2.87 mm apart.
  SimSnapshot s;
  s.planes.push_back({{0, 0, 1.05}, {0.3, 0, -1}, {0.5, 0.5, 0.5}, 0});
  s.planes.back().normal = {0.3 / std::hypot(0.3, 1.0), 0, -1 / std::hypot(0.3, 1.0)};
  StillScene scene(s);
  SimRenderer renderer(axisCamera(), only([](SimEffects& e) { e.depthQuantisation = true; }), 1);
  Frame f;
  renderer.render(scene, 0, 0.0, f);
  std::set<uint16_t> levels(f.depth.begin(), f.depth.end());
  std::vector<uint16_t> sorted(levels.begin(), levels.end());
  int checked = 0;
  for (size_t i = 1; i < sorted.size(); ++i) {
    const double z = 0.5e-3 * (sorted[i] + sorted[i - 1]);
    if (z < 0.95 || z > 1.05) continue;
    const double expected_mm = 1000.0 * z * z * 0.125 / (580 * 0.075);
    EXPECT_NEAR(sorted[i] - sorted[i - 1], expected_mm, 1.01);  // mm rounding
    ++checked;
  }
  EXPECT_GT(checked, 20);
}

TEST(SimRender, DepthNoiseGrowsWithTheSquareOfDistance) {
  // sigma_z = z^2 sigma_d / (f b): 0.067 px -> 1.5 mm at 1 m, 6.2 mm at 2 m.
  for (double z : {1.0, 2.0}) {
    SimSnapshot s;
    s.planes.push_back(wallAt(z));
    StillScene scene(s);
    SimRenderer renderer(axisCamera(), only([](SimEffects& e) { e.depthNoise = true; }), 7);
    Frame f;
    renderer.render(scene, 0, 0.0, f);
    double sum = 0, sumSq = 0;
    for (uint16_t d : f.depth) {
      sum += d;
      sumSq += double(d) * d;
    }
    const double n = static_cast<double>(f.depth.size());
    const double sigma_mm = std::sqrt(sumSq / n - (sum / n) * (sum / n));
    const double expected_mm = 1000 * z * z * std::hypot(0.06, 0.03) / (580 * 0.075);
    EXPECT_NEAR(sigma_mm, std::hypot(expected_mm, 0.29), 0.1 * expected_mm) << "z " << z;
    EXPECT_NEAR(sum / n, 1000 * z, 0.5);
  }
}

TEST(SimRender, ProjectorShadowLiesLeftOfANearObjectAndIsAsWideAsTheDisparityJump) {
  SimSnapshot s;
  s.planes.push_back(wallAt(2.0));
  SimBox box;
  box.centre = {0, 0, 1.0};
  box.halfSize_m = {0.1, 0.1, 0.01};
  s.boxes.push_back(box);
  StillScene scene(s);
  SimRenderer renderer(axisCamera(), only([](SimEffects& e) { e.projectorShadows = true; }), 1);
  Frame f;
  renderer.render(scene, 0, 0.0, f);
  // Box spans x = +-0.1 at z = 0.99: u in 320 +- 53. Shadow width fx b (1/0.99 - 1/2.0).
  int left = 0, right = 0;
  for (int u = 0; u < 640; ++u) {
    if (depthAt(f, u, 240) != 0) continue;
    (u < 320 ? left : right)++;
  }
  const double expected = 525 * 0.075 * (1 / 0.99 - 1 / 2.0);
  EXPECT_NEAR(left, expected, 1.5);
  EXPECT_EQ(right, 0);
  EXPECT_EQ(depthAt(f, 320, 240), 990);
}

std::vector<uint8_t> checkerCells() {
  std::vector<uint8_t> cells(36, 0);
  for (int r = 1; r < 5; ++r)
    for (int c = 1; c < 5; ++c) cells[r * 6 + c] = ((r + c) % 2) ? 255 : 0;
  return cells;
}

TEST(SimRender, MarkersShowTheirInkWhenFacingAndVanishWhenTurnedAwayOrCovered) {
  // Ink area in pixels against a white wall (the paper's reflectance): each pixel's
  // darkening in linear light relative to full ink, so a half-covered edge pixel counts one
  // half; and a plain count of clearly dark pixels.
  auto render = [](SimVec3 normal, bool covered) {
    SimSnapshot s;
    s.planes.push_back(wallAt(1.2));
    s.planes.back().colour = {0.8, 0.8, 0.8};
    StillScene bare(s);
    SimMarker m;
    // Off the pixel grid by a fraction: with edges exactly between sub-samples the 4 x 4
    // coverage would be biased by 1/8 px per edge.
    m.centre = {0.0011, 0.0007, 1.0};
    m.normal = normal;
    m.cells = checkerCells();
    m.covered = covered;
    s.markers.push_back(m);
    StillScene scene(s);
    Frame f, wall;
    SimRenderer(axisCamera(), SimEffects::ideal(), 1).render(scene, 0, 0.0, f);
    SimRenderer(axisCamera(), SimEffects::ideal(), 1).render(bare, 0, 0.0, wall);
    auto linear = [](uint8_t g) { return std::pow(g / 255.0, 2.2); };
    double inkArea = 0;
    int darkPixels = 0;
    for (size_t i = 1; i < f.colorBgr.size(); i += 3) {
      const double w = linear(wall.colorBgr[i]), g = linear(f.colorBgr[i]);
      inkArea += std::clamp((w - g) / (w * (1 - 0.04 / 0.8)), 0.0, 1.0);
      darkPixels += g < 0.3 * w;
    }
    return std::make_tuple(inkArea, darkPixels, f);
  };
  // 50 mm at 1 m = 26.25 px; ink covers 28 of 36 cells (frame 20 + 8 of the inner 16).
  const auto facing = render({0, 0, -1}, false);
  EXPECT_NEAR(std::get<0>(facing), 26.25 * 26.25 * 28 / 36, 8);
  EXPECT_EQ(depthAt(std::get<2>(facing), 320, 240), 1000);
  EXPECT_EQ(std::get<1>(render({0, 0, 1}, false)), 0);
  EXPECT_EQ(std::get<1>(render({0, 0, -1}, true)), 0);
  // Tilted 60 degrees about the vertical: foreshortened to half the width.
  const auto tilted = render({std::sin(1.047), 0, -std::cos(1.047)}, false);
  EXPECT_NEAR(std::get<1>(tilted), 0.5 * std::get<1>(facing), 0.1 * std::get<1>(facing));
}

// A ball crossing the image at 1 m/s, 1 m away.
class MovingBall : public SimScene {
 public:
  SimSnapshot snapshotAt(double t) const override {
    SimSnapshot s;
    s.planes.push_back({{0, 0, 2.0}, {0, 0, -1}, {0.8, 0.8, 0.8}, 0});
    SimEllipsoid ball;
    ball.centre = {-0.5 + 1.0 * t, 0, 1.0};
    ball.semiAxes_m = {0.1, 0.1, 0.1};
    ball.colour = {0.01, 0.01, 0.01};  // darker than 40 levels wherever the light falls
    s.ellipsoids.push_back(ball);
    return s;
  }
  double duration_s() const override { return 1.0; }
};

TEST(SimRender, MotionBlurSmearsMovingEdgesOverTheExposure) {
  // At 1 m/s and 1 m the image moves 525 px/s: a 12 ms exposure smears each vertical edge
  // of the ball over ~6.3 px; without blur an edge is one anti-aliasing pixel at most.
  auto mixedPixels = [](bool blur) {
    SimEffects e = SimEffects::ideal();
    e.motionBlur = blur;
    e.blurSamples = 8;
    MovingBall scene;
    SimRenderer renderer(axisCamera(), e, 1);
    Frame f;
    for (int k = 0; k < 3; ++k) renderer.render(scene, k, 0.5 + k / 30.0, f);  // warm the cache
    int mixed = 0;
    const uint8_t wall = f.colorBgr[3 * (240 * 640 + 5) + 1];
    for (int u = 0; u < 640; ++u) {
      const uint8_t g = f.colorBgr[3 * (240 * 640 + u) + 1];
      if (g > 60 && g < wall - 8) ++mixed;
    }
    return mixed;
  };
  const int sharp = mixedPixels(false), blurred = mixedPixels(true);
  EXPECT_LE(sharp, 2);
  EXPECT_NEAR(blurred, 2 * 525 * 0.012, 4);
}

TEST(SimRender, ExposureDriftChangesBrightnessSlowlyWithinItsAmplitude) {
  SimSnapshot s;
  s.planes.push_back(wallAt(2.0));
  StillScene scene(s);
  SimEffects e = only([](SimEffects& x) { x.exposureDrift = true; });
  SimRenderer renderer(axisCamera(), e, 3);
  Frame f;
  double lo = 1e9, hi = 0, previous = -1, largestStep = 0;
  for (int k = 0; k < 300; ++k) {
    renderer.render(scene, k, k / 10.0, f);
    const double level = std::pow(f.colorBgr[3 * (240 * 640 + 320) + 1] / 255.0, 2.2);
    lo = std::min(lo, level);
    hi = std::max(hi, level);
    if (previous > 0) largestStep = std::max(largestStep, std::abs(level / previous - 1));
    previous = level;
  }
  EXPECT_GT(hi / lo, 1.08);                          // it drifts
  EXPECT_LT(hi / lo, (1 + 0.1) / (1 - 0.1) + 0.02);  // within +-10%
  EXPECT_LT(largestStep, 0.03);                      // slowly: < 3% per 0.1 s
}

TEST(SimRender, BlackInkSometimesReturnsNoDepth) {
  SimSnapshot s;
  s.planes.push_back(wallAt(1.2));
  SimMarker m;
  m.centre = {0.0011, 0.0007, 1.0};
  m.cells = checkerCells();
  s.markers.push_back(m);
  StillScene scene(s);
  SimEffects e = only([](SimEffects& x) { x.inkDropout = true; });
  int episodes = 0;
  for (int k = 0; k < 40; ++k) {
    SimRenderer renderer(axisCamera(), e, 2);
    Frame f;
    renderer.render(scene, k, 0.5 * k, f);  // one half-second episode each
    // The black frame cell at the marker's top-left corner, and white paper by its side.
    const int u = 320 - 11, v = 240 - 11;
    const bool gone = depthAt(f, u, v) == 0;
    EXPECT_NE(depthAt(f, 320 - 15, 240), 0);  // white border keeps its depth
    episodes += gone;
  }
  EXPECT_NEAR(episodes / 40.0, 0.2, 0.15);  // inkDropoutProbability
}

TEST(SimClock, RateBetween25And30HzWithJitterAndDrops) {
  SimFrameClock clock(SimEffects{}, 3);
  std::vector<double> t;
  for (int i = 0; i < 3000; ++i) t.push_back(clock.next());
  EXPECT_EQ(t.front(), 0.0);
  int longGaps = 0;
  for (size_t i = 1; i < t.size(); ++i) {
    const double dt = t[i] - t[i - 1];
    ASSERT_GT(dt, 0.25 / 30);
    ASSERT_LT(dt, 5.8 / 30);
    longGaps += dt > 1.5 / 30;
  }
  const double rate = (t.size() - 1) / (t.back() - t.front());
  EXPECT_GE(rate, 25.0);
  EXPECT_LE(rate, 30.0);
  EXPECT_NEAR(static_cast<double>(longGaps) / t.size(), 0.05, 0.015);
  SimFrameClock ideal(SimEffects::ideal(), 3);
  for (int i = 0; i < 100; ++i) EXPECT_DOUBLE_EQ(ideal.next(), i / 30.0);
  SimFrameClock again(SimEffects{}, 3);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(again.next(), t[i]);
}

TEST(SimRender, SameSeedSameBytesOtherSeedOtherNoise) {
  SimSnapshot s;
  s.planes.push_back(wallAt(1.5));
  SimCapsule arm{{-0.2, -0.2, 1.2}, {0.2, 0.2, 1.2}, 0.05, {0.7, 0.5, 0.4}};
  s.capsules.push_back(arm);
  StillScene scene(s);
  Frame a, b, c;
  SimRenderer(axisCamera(), SimEffects{}, 11).render(scene, 4, 0.5, a);
  SimRenderer(axisCamera(), SimEffects{}, 11).render(scene, 4, 0.5, b);
  SimRenderer(axisCamera(), SimEffects{}, 12).render(scene, 4, 0.5, c);
  EXPECT_EQ(a.colorBgr, b.colorBgr);
  EXPECT_EQ(a.depth, b.depth);
  EXPECT_NE(a.colorBgr, c.colorBgr);
  EXPECT_NE(a.depth, c.depth);
}

}  // namespace
