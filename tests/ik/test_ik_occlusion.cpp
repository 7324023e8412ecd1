// Occlusions (cost 3, pins 4a/b): the paper's Fig. 5 case, the mirror case, a lost shoulder.
#include "ik_synthetic.h"

#include <gtest/gtest.h>

#include <cstdio>

namespace armcap {
namespace {

using algo::deg2rad;

// Minimum-jerk profile 0 -> 1 over [0, 1].
double minimumJerk(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10 - 15 * u + 6 * u * u);
}

// A reach of the paper's protocol: rest -> hand at chest height in front -> rest, 2.5 s each
// way with 1 s holds; peak joint speed 1.875 · 70° / 2.5 s = 53 °/s.
algo::JointAngles reach(double t_s) {
  const algo::JointAngles rest{deg2rad(10), deg2rad(10), deg2rad(5), deg2rad(25)};
  const algo::JointAngles target{deg2rad(80), deg2rad(35), deg2rad(25), deg2rad(85)};
  const double cycle = std::fmod(t_s, 7.0);
  const double s = cycle < 1.0   ? 0.0
                   : cycle < 3.5 ? minimumJerk((cycle - 1.0) / 2.5)
                   : cycle < 4.5 ? 1.0
                                 : 1.0 - minimumJerk((cycle - 4.5) / 2.5);
  algo::JointAngles th;
  for (int i = 0; i < 4; ++i) th[i] = rest[i] + s * (target[i] - rest[i]);
  return th;
}

struct PointError {
  double mean_mm = 0, max_mm = 0;
};

PointError elbowError(const algo::IkResult& r, const testing::SyntheticTrial& trial,
                      std::size_t first, std::size_t count) {
  PointError e;
  for (std::size_t t = first; t < first + count; ++t) {
    const algo::Vec3& a = r.samples[t].model_m.elbow;
    const algo::Vec3& b = trial.truthPoints_m[t].elbow;
    const double d = 1e3 * std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) +
                                     (a.z - b.z) * (a.z - b.z));
    e.mean_mm += d / count;
    e.max_mm = std::max(e.max_mm, d);
  }
  return e;
}

TEST(IkOcclusion, Fig5ElbowMissingFor150SamplesDuringAReach) {
  auto trial = testing::makeTrial(reach, 14.0, 30.0, 0.004, 5);
  // 150 samples (5 s) from the start of the first reach through the return.
  const std::size_t first = 30, count = 150;
  for (std::size_t t = first; t < first + count; ++t) trial.input.elbow_m[t] = algo::kMissingVec3;
  const algo::IkResult r = algo::solveIk(trial.input, algo::IkSettings{});
  const PointError e = elbowError(r, trial, first, count);
  const PointError seen = elbowError(r, trial, first + count, 200);
  std::printf(
      "Fig. 5 case: reconstructed elbow error over the 150 occluded samples: mean %.1f mm, "
      "max %.1f mm (visible part after it: mean %.1f mm); hand residual RMS %.1f mm\n",
      e.mean_mm, e.max_mm, seen.mean_mm, 1e3 * r.report.handResidualRms_m);
  // Measured 30 mm mean, 60 mm max (the paper's cost (3) alone, without the swivel
  // reference, gave 64 / 109 mm on this case): the elbow is not observable from the hand,
  // so this bounds how good the prior is, with margin.
  EXPECT_LT(e.mean_mm, 40.0);
  EXPECT_LT(e.max_mm, 80.0);
  EXPECT_EQ(r.report.elbowMissingSamples, count);
  ASSERT_EQ(r.report.occlusions.size(), 1u);
  EXPECT_EQ(r.report.occlusions[0].marker, algo::IkOcclusion::Marker::Elbow);
  EXPECT_EQ(r.report.occlusions[0].first, first);
  EXPECT_EQ(r.report.occlusions[0].count, count);
  EXPECT_TRUE(r.samples[first].flags & algo::kOcclusionPinned);
  EXPECT_TRUE(r.samples[first + count - 1].flags & algo::kOcclusionPinned);
  // Continuity at the seams: pins (4a, 4b) keep the elbow from jumping (4 mm noise).
  for (std::size_t t : {first, first + count}) {
    const algo::Vec3& a = r.samples[t - 1].model_m.elbow;
    const algo::Vec3& b = r.samples[t].model_m.elbow;
    EXPECT_LT(std::hypot(a.x - b.x, a.y - b.y, a.z - b.z), 0.02) << "jump at sample " << t;
  }
  EXPECT_EQ(r.report.notEstimatedSamples, 0u);
}

TEST(IkOcclusion, HandMissingIsTheMirrorCase) {
  auto trial = testing::makeTrial(reach, 7.0, 30.0, 0.002, 6);
  const std::size_t first = 40, count = 60;
  for (std::size_t t = first; t < first + count; ++t) trial.input.hand_m[t] = algo::kMissingVec3;
  const algo::IkResult r = algo::solveIk(trial.input, algo::IkSettings{});
  double handMax_mm = 0, elbowMax_mm = 0;
  for (std::size_t t = first; t < first + count; ++t) {
    const auto& m = r.samples[t].model_m;
    const auto& truth = trial.truthPoints_m[t];
    handMax_mm =
        std::max(handMax_mm, 1e3 * std::hypot(m.hand.x - truth.hand.x, m.hand.y - truth.hand.y,
                                              m.hand.z - truth.hand.z));
    elbowMax_mm =
        std::max(elbowMax_mm, 1e3 * std::hypot(m.elbow.x - truth.elbow.x, m.elbow.y - truth.elbow.y,
                                               m.elbow.z - truth.elbow.z));
  }
  std::printf(
      "hand missing 2 s: elbow max error %.1f mm (seen), hand max error %.1f mm (bridged)\n",
      elbowMax_mm, handMax_mm);
  EXPECT_LT(elbowMax_mm, 10.0);  // still measured: the elbow term holds θ1, θ2
  EXPECT_LT(handMax_mm, 80.0);   // θ3, θ4 from θref (measured 51 mm): bounded, not exact
  EXPECT_EQ(r.report.handMissingSamples, count);
  EXPECT_EQ(r.report.notEstimatedSamples, 0u);
}

TEST(IkOcclusion, LostShoulderIsBridgedAndBothLimbMarkersLostIsNaN) {
  auto trial = testing::makeTrial(testing::smoothMotion, 4.0, 30.0, 0.0, 1);
  for (std::size_t t = 20; t < 30; ++t) trial.input.shoulder_m[t] = algo::kMissingVec3;
  for (std::size_t t = 60; t < 70; ++t) {
    trial.input.elbow_m[t] = algo::kMissingVec3;
    trial.input.hand_m[t] = algo::kMissingVec3;
  }
  const algo::IkResult r = algo::solveIk(trial.input, algo::IkSettings{});
  EXPECT_EQ(r.report.shoulderBridgedSamples, 10u);
  EXPECT_EQ(r.report.notEstimatedSamples, 10u);
  for (std::size_t t = 60; t < 70; ++t) {
    EXPECT_TRUE(std::isnan(r.samples[t].theta_rad[0]));
    EXPECT_TRUE(r.samples[t].flags & algo::kNotEstimated);
  }
  // The shoulder did not move, so bridging it is exact: angles as good as elsewhere.
  for (std::size_t t = 20; t < 30; ++t) {
    EXPECT_TRUE(r.samples[t].flags & algo::kShoulderBridged);
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(r.samples[t].theta_rad[j], trial.truth_rad[t][j], 1e-3);
  }
  EXPECT_NEAR(r.samples[80].theta_rad[0], trial.truth_rad[80][0], 1e-3);  // recovers after
}

TEST(IkOcclusion, NothingKnownGivesNotSolvedNotACrash) {
  auto trial = testing::makeTrial(testing::smoothMotion, 1.0, 30.0, 0.0, 1);
  for (auto& p : trial.input.shoulder_m) p = algo::kMissingVec3;
  const algo::IkResult r = algo::solveIk(trial.input, algo::IkSettings{});
  EXPECT_EQ(r.report.status, algo::IkStatus::NotSolved);
  EXPECT_EQ(r.report.notEstimatedSamples, trial.truth_rad.size());
}

}  // namespace
}  // namespace armcap
