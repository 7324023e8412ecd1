// Unit tests of the whole marker chain: resample, gap fill, low-pass on a shared grid.
#include <armcap/algo/signal.h>

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace {

using armcap::algo::ConditionedMarkers;
using armcap::algo::conditionMarkers;
using armcap::algo::isMissing;
using armcap::algo::kMissingVec3;
using armcap::algo::kPi;
using armcap::algo::SignalChainParams;
using armcap::algo::Vec3;

TEST(SignalChain, ThreeMarkersShareOneGridAndGapsAreHandled) {
  // 4 s at ~27 Hz with jitter, a 0.5 Hz reach; the elbow misses 2 frames (filled) and
  // 20 frames (an occlusion the IK must bridge).
  std::vector<double> times{100.0};
  for (int i = 1; i < 108; ++i) times.push_back(times.back() + 1.0 / 27.0 + 0.003 * std::sin(i));
  std::vector<std::vector<Vec3>> markers(3);
  for (double t : times) {
    const double s = std::sin(2.0 * kPi * 0.5 * (t - 100.0));
    markers[0].push_back({0.0, 0.0, 0.0});
    markers[1].push_back({0.3 * s, -0.3, 0.1});
    markers[2].push_back({0.6 * s, -0.5, 0.2 * s});
  }
  markers[1][30] = markers[1][31] = kMissingVec3;
  for (int i = 60; i < 80; ++i) markers[1][i] = kMissingVec3;
  markers[0][0] = kMissingVec3;  // the grid still starts at 100.0: the others are seen

  const ConditionedMarkers out = conditionMarkers(times, markers);
  EXPECT_DOUBLE_EQ(out.grid.start_s, 100.0);
  EXPECT_DOUBLE_EQ(out.grid.rate_Hz, 30.0);
  EXPECT_EQ(out.grid.count,
            static_cast<std::size_t>(std::floor((times.back() - 100.0) * 30.0)) + 1);
  ASSERT_EQ(out.markers.size(), 3u);
  ASSERT_EQ(out.gapFill.size(), 3u);
  for (const auto& m : out.markers) EXPECT_EQ(m.size(), out.grid.count);

  // Elbow: the 2-frame hole becomes < 5 grid samples and is filled; the 20-frame one is not.
  EXPECT_EQ(out.gapFill[1].gapsFilled, 1u);
  ASSERT_EQ(out.gapFill[1].occlusions.size(), 1u);
  const auto& occlusion = out.gapFill[1].occlusions[0];
  EXPECT_GT(occlusion.start_s, times[59]);
  EXPECT_LT(occlusion.end_s, times[80]);
  EXPECT_GE(occlusion.lastIndex - occlusion.firstIndex + 1, 20u);
  // Shoulder: a missing first frame is one edge occlusion (its grid samples).
  ASSERT_EQ(out.gapFill[0].occlusions.size(), 1u);
  EXPECT_TRUE(out.gapFill[0].occlusions[0].atEdge);

  // The filtered reach stays within 1 mm + 2% of the truth away from the edges (6 Hz
  // low-pass barely touches a 0.5 Hz movement).
  for (std::size_t k = 10; k + 10 < out.grid.count; ++k) {
    const Vec3& hand = out.markers[2][k];
    ASSERT_FALSE(isMissing(hand));
    const double s = std::sin(2.0 * kPi * 0.5 * (out.grid.time_s(k) - 100.0));
    EXPECT_NEAR(hand.x, 0.6 * s, 0.001 + 0.02 * 0.6) << "k=" << k;
  }
}

TEST(SignalChain, LowerGapFillLimitAlsoLimitsLinearBridging) {
  // Dropped frames: 0.1 s without input (3 output periods) on a ramp. Default limits (5)
  // bridge it linearly; with a gap-fill limit of 2, neither stage may invent it.
  std::vector<double> times;
  std::vector<std::vector<Vec3>> markers(1);
  for (int i = 0; i < 60; ++i) {
    if (i > 20 && i < 23) continue;  // frames 21 and 22 dropped: 20 -> 23 is 0.1 s
    times.push_back(i / 30.0);
    markers[0].push_back({i / 30.0, 0.0, 0.0});
  }
  SignalChainParams params;
  params.filterEnabled = false;
  ConditionedMarkers out = conditionMarkers(times, markers, params);
  EXPECT_NEAR(out.markers[0][21].x, 21 / 30.0, 1e-9);
  EXPECT_TRUE(out.gapFill[0].occlusions.empty());
  params.gapFill.maxGap_samples = 2;
  out = conditionMarkers(times, markers, params);
  EXPECT_TRUE(isMissing(out.markers[0][21]));
  EXPECT_TRUE(isMissing(out.markers[0][22]));
  ASSERT_EQ(out.gapFill[0].occlusions.size(), 1u);
  EXPECT_EQ(out.gapFill[0].occlusions[0].firstIndex, 21u);
  EXPECT_EQ(out.gapFill[0].occlusions[0].lastIndex, 22u);
  EXPECT_DOUBLE_EQ(armcap::algo::boundedByGapFill({}, params.gapFill).maxInterval_periods, 2.0);
  EXPECT_DOUBLE_EQ(armcap::algo::boundedByGapFill({}, {}).maxInterval_periods, 5.0);
}

TEST(SignalChain, MismatchedSizesThrow) {
  std::vector<std::vector<Vec3>> markers(1, std::vector<Vec3>(3));
  EXPECT_THROW(conditionMarkers({0.0, 0.1}, markers), std::invalid_argument);
}

TEST(SignalChain, NothingValidGivesEmptyOutput) {
  std::vector<std::vector<Vec3>> markers(2, std::vector<Vec3>(3, kMissingVec3));
  const ConditionedMarkers out = conditionMarkers({0.0, 0.1, 0.2}, markers);
  EXPECT_EQ(out.grid.count, 0u);
  ASSERT_EQ(out.markers.size(), 2u);
  EXPECT_TRUE(out.markers[0].empty());
}

}  // namespace
