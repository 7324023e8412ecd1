// Segment lengths from marker data: robust median and MAD rejection on synthetic markers.
#include <armcap/algo/segment_lengths.h>

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

namespace armcap::algo {
namespace {

struct MarkerSeries {
  std::vector<Vec3> shoulder, elbow, hand;
  int outliers = 0;
};

// Markers of a moving arm (true l1 = 0.29 m, l2 = 0.36 m), shoulder displaced in camera
// space, 4 mm Gaussian noise per coordinate, every 10th hand sample mistracked 0.25 m away
// (a background blob), every 17th elbow sample missing.
MarkerSeries syntheticMarkers(int samples) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.004);
  MarkerSeries m;
  const ArmLengths truth{0.29, 0.36};
  for (int t = 0; t < samples; ++t) {
    const double phase = 0.05 * t;
    const JointAngles theta{1.2 * std::sin(phase), 0.5 + 0.4 * std::sin(0.7 * phase),
                            0.3 * std::cos(phase), 0.9 + 0.6 * std::sin(1.3 * phase)};
    const ArmPoints p = forwardKinematics(theta, truth, Side::Right);
    const Vec3 origin{0.1, 0.2 + 0.01 * std::sin(phase), 1.5};
    auto noisy = [&](const Vec3& v) {
      return Vec3{origin.x + v.x + noise(rng), origin.y + v.y + noise(rng),
                  origin.z + v.z + noise(rng)};
    };
    m.shoulder.push_back(noisy({0, 0, 0}));
    m.elbow.push_back(t % 17 == 0 ? kMissingVec3 : noisy(p.elbow));
    Vec3 hand = noisy(p.hand);
    if (t % 10 == 0) hand.x += 0.25;
    // An outlier is a sample whose distance is more than 5 cm off (a jump at an angle can
    // leave the distance unchanged, and then it is harmless to the length).
    const Vec3& elbow = m.elbow.back();
    if (!isMissing(elbow) &&
        std::abs(std::hypot(hand.x - elbow.x, hand.y - elbow.y, hand.z - elbow.z) - 0.36) > 0.05) {
      ++m.outliers;
    }
    m.hand.push_back(hand);
  }
  return m;
}

TEST(SegmentLengths, RobustEstimateRecoversTrueLengthsDespiteOutliersAndGaps) {
  const MarkerSeries m = syntheticMarkers(600);
  const SegmentLengths result = resolveSegmentLengths(m.shoulder, m.elbow, m.hand, kNaN, kNaN);
  EXPECT_EQ(result.upperArm.source, LengthSource::Estimated);
  EXPECT_EQ(result.forearm.source, LengthSource::Estimated);
  // Noise of 4 mm per coordinate: the median of 550 samples lands within 1.5 mm.
  EXPECT_NEAR(result.lengths.upperArm_m, 0.29, 0.0015);
  EXPECT_NEAR(result.lengths.forearm_m, 0.36, 0.0015);
  const int present = 600 - (600 + 16) / 17;
  EXPECT_EQ(result.upperArm.validSamples, present);
  EXPECT_EQ(result.forearm.validSamples, present);
  // Every harmful outlier is rejected, and few good ones (3.5 sigma: ~0.05%); the
  // jumps that leave the distance within 5 cm may go either way.
  EXPECT_GE(result.forearm.rejectedSamples, m.outliers);
  EXPECT_LE(result.forearm.rejectedSamples, present / 10 + 1);
  EXPECT_GT(m.outliers, 40);
  EXPECT_EQ(result.forearm.usedSamples + result.forearm.rejectedSamples, present);
  // Distance noise of two 4 mm points: sd about 5.7 mm; the robust spread sees that.
  EXPECT_GT(result.forearm.spread_m, 0.003);
  EXPECT_LT(result.forearm.spread_m, 0.008);
}

TEST(SegmentLengths, PlainMeanWouldBeBiasedByTheOutliers) {
  // Guards the test above: without rejection the forearm would come out over 2 cm long.
  const MarkerSeries m = syntheticMarkers(600);
  double sum = 0.0;
  int n = 0;
  for (std::size_t t = 0; t < m.hand.size(); ++t) {
    if (isMissing(m.elbow[t])) continue;
    sum += std::hypot(m.hand[t].x - m.elbow[t].x, m.hand[t].y - m.elbow[t].y,
                      m.hand[t].z - m.elbow[t].z);
    ++n;
  }
  EXPECT_GT(sum / n - 0.36, 0.01);
}

TEST(SegmentLengths, MeasuredLengthWinsAndEstimateIsStillReported) {
  const MarkerSeries m = syntheticMarkers(200);
  const SegmentLengths result = resolveSegmentLengths(m.shoulder, m.elbow, m.hand, 0.305, kNaN);
  EXPECT_EQ(result.upperArm.source, LengthSource::Measured);
  EXPECT_EQ(result.lengths.upperArm_m, 0.305);
  EXPECT_NEAR(result.upperArm.estimated_m, 0.29, 0.003);
  EXPECT_EQ(result.forearm.source, LengthSource::Estimated);
}

TEST(SegmentLengths, TooFewValidSamplesFallBackToTheConfiguredLengths) {
  std::vector<Vec3> shoulder(30, Vec3{0, 0, 0}), elbow(30, kMissingVec3),
      hand(30, Vec3{0, -0.6, 0});
  for (int t = 0; t < 5; ++t) elbow[t] = {0, -0.28, 0};
  SegmentLengthParameters parameters;
  parameters.fallback = {0.31, 0.33};
  const SegmentLengths result =
      resolveSegmentLengths(shoulder, elbow, hand, kNaN, kNaN, parameters);
  EXPECT_EQ(result.upperArm.source, LengthSource::Fallback);
  EXPECT_EQ(result.lengths.upperArm_m, 0.31);
  EXPECT_EQ(result.upperArm.validSamples, 5);
  EXPECT_NEAR(result.upperArm.estimated_m, 0.28, 1e-12);  // still reported
  EXPECT_EQ(result.lengths.forearm_m, 0.33);
}

TEST(SegmentLengths, RobustLengthByHand) {
  // median 2.5; |d − 2.5| = 1.5, 0.5, 0.5, 97.5 -> MAD 1.0, sigma 1.4826, limit 5.19:
  // 100 is rejected, the median of {1, 2, 3} is 2 and its MAD 1.
  const SegmentLengthEstimate e = robustLength({1.0, 2.0, kNaN, 3.0, 100.0}, 3.5);
  EXPECT_EQ(e.validSamples, 4);
  EXPECT_EQ(e.usedSamples, 3);
  EXPECT_EQ(e.rejectedSamples, 1);
  EXPECT_DOUBLE_EQ(e.estimated_m, 2.0);
  EXPECT_DOUBLE_EQ(e.spread_m, 1.4826);
  const SegmentLengthEstimate none = robustLength({kNaN}, 3.5);
  EXPECT_EQ(none.validSamples, 0);
  EXPECT_TRUE(std::isnan(none.estimated_m));
}

TEST(SegmentLengths, ContractViolationsThrow) {
  std::vector<Vec3> three(3), two(2);
  EXPECT_THROW(resolveSegmentLengths(three, three, two, kNaN, kNaN), std::invalid_argument);
  EXPECT_THROW(resolveSegmentLengths(three, three, three, -0.3, kNaN), std::invalid_argument);
  EXPECT_THROW(resolveSegmentLengths(three, three, three, kNaN, INFINITY), std::invalid_argument);
}

}  // namespace
}  // namespace armcap::algo
