// Unit tests of cubic-spline gap filling (paper II.B: gaps of less than 5 samples).
#include <armcap/algo/signal.h>

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace {

using armcap::algo::fillGaps;
using armcap::algo::GapFillParams;
using armcap::algo::GapFillReport;
using armcap::algo::isMissing;
using armcap::algo::kMissingVec3;
using armcap::algo::kNaN;
using armcap::algo::kPi;
using armcap::algo::Vec3;

std::vector<double> gridTimes(std::size_t count, double rate_Hz = 30.0, double start_s = 5.0) {
  std::vector<double> t(count);
  for (std::size_t i = 0; i < count; ++i) t[i] = start_s + i / rate_Hz;
  return t;
}

TEST(GapFill, NaturalSplineMatchesHandValues) {
  // Knots (0,0) (1,1) | gap at 2 | (3,1) (4,0), natural end conditions. By hand (and
  // scipy.interpolate.CubicSpline(bc_type='natural')): M1 = M2 = -3/4, s(2) = 1.375.
  const std::vector<double> times{0, 1, 2, 3, 4};
  std::vector<double> values{0, 1, kNaN, 1, 0};
  GapFillParams params;
  params.supportSamples = 2;
  const GapFillReport report = fillGaps(times, values, params);
  EXPECT_NEAR(values[2], 1.375, 1e-12);
  EXPECT_EQ(report.gapsFilled, 1u);
  EXPECT_EQ(report.samplesFilled, 1u);
  EXPECT_TRUE(report.occlusions.empty());
}

TEST(GapFill, LinearDataIsFilledExactly) {
  const std::vector<double> times = gridTimes(30);
  std::vector<double> values;
  for (double t : times) values.push_back(-3.0 * t + 2.0);
  for (int i = 10; i < 14; ++i) values[i] = kNaN;  // 4 samples < 5: filled
  fillGaps(times, values);
  for (std::size_t i = 0; i < values.size(); ++i) {
    EXPECT_NEAR(values[i], -3.0 * times[i] + 2.0, 1e-9) << "i=" << i;
  }
}

TEST(GapFill, SmoothMotionIsRecoveredClosely) {
  // 1 Hz sine at 30 Hz (a fast reach), 4 missing samples: the natural spline through three
  // knots either side stays within 0.006 of the unit amplitude (scipy gives 0.00513).
  const std::vector<double> times = gridTimes(60, 30.0, 0.0);
  std::vector<double> values, truth;
  for (double t : times) truth.push_back(std::sin(2.0 * kPi * t));
  values = truth;
  for (int i = 20; i < 24; ++i) values[i] = kNaN;
  fillGaps(times, values);
  double worst = 0.0;
  for (int i = 20; i < 24; ++i) worst = std::max(worst, std::fabs(values[i] - truth[i]));
  EXPECT_LT(worst, 0.006);
  EXPECT_GT(worst, 0.004);  // it is a spline, not the truth: the number is the scipy one
}

TEST(GapFill, LongAndEdgeGapsStayMissingAndAreReported) {
  const std::vector<double> times = gridTimes(40);
  std::vector<double> values(40, 1.0);
  values[0] = values[1] = kNaN;                    // edge: never extrapolated
  for (int i = 10; i < 15; ++i) values[i] = kNaN;  // 5 samples: not < 5, stays
  for (int i = 20; i < 24; ++i) values[i] = kNaN;  // 4 samples: filled
  values[30] = kNaN;                               // 1 sample: filled
  values[39] = kNaN;                               // edge
  const GapFillReport report = fillGaps(times, values);
  EXPECT_EQ(report.gapsFilled, 2u);
  EXPECT_EQ(report.samplesFilled, 5u);
  ASSERT_EQ(report.occlusions.size(), 3u);
  EXPECT_EQ(report.occlusions[0].firstIndex, 0u);
  EXPECT_EQ(report.occlusions[0].lastIndex, 1u);
  EXPECT_TRUE(report.occlusions[0].atEdge);
  EXPECT_EQ(report.occlusions[1].firstIndex, 10u);
  EXPECT_EQ(report.occlusions[1].lastIndex, 14u);
  EXPECT_FALSE(report.occlusions[1].atEdge);
  EXPECT_NEAR(report.occlusions[1].start_s, 5.0 + 10 / 30.0, 1e-12);
  EXPECT_NEAR(report.occlusions[1].end_s, 5.0 + 14 / 30.0, 1e-12);
  EXPECT_EQ(report.occlusions[2].firstIndex, 39u);
  EXPECT_TRUE(report.occlusions[2].atEdge);
  for (int i = 10; i < 15; ++i) EXPECT_TRUE(std::isnan(values[i]));
  for (int i = 20; i < 24; ++i) EXPECT_NEAR(values[i], 1.0, 1e-12);
  EXPECT_NEAR(values[30], 1.0, 1e-12);
}

TEST(GapFill, LimitIsConfigurable) {
  const std::vector<double> times = gridTimes(30);
  std::vector<double> values(30, 2.0);
  for (int i = 10; i < 17; ++i) values[i] = kNaN;  // 7 samples
  GapFillParams params;
  params.maxGap_samples = 8;
  const GapFillReport report = fillGaps(times, values, params);
  EXPECT_EQ(report.samplesFilled, 7u);
  EXPECT_NEAR(values[13], 2.0, 1e-12);
}

TEST(GapFill, KnotsSkipOtherGapsAndUseOriginalSamplesOnly) {
  // Two one-sample gaps two samples apart on a line: each spline uses the valid samples
  // around it (not the other gap's filled value), and a line is still reproduced exactly.
  const std::vector<double> times = gridTimes(20);
  std::vector<double> values;
  for (double t : times) values.push_back(4.0 * t);
  values[8] = kNaN;
  values[10] = kNaN;
  const GapFillReport report = fillGaps(times, values);
  EXPECT_EQ(report.gapsFilled, 2u);
  EXPECT_NEAR(values[8], 4.0 * times[8], 1e-9);
  EXPECT_NEAR(values[10], 4.0 * times[10], 1e-9);
}

TEST(GapFill, Vec3SharesKnotsAndTreatsPartialAsMissing) {
  const std::vector<double> times = gridTimes(20);
  std::vector<Vec3> values;
  for (double t : times) values.push_back({t, 2.0 * t, -t});
  values[5] = {kNaN, 1.0, 1.0};  // partly missing = missing
  values[6] = kMissingVec3;
  const GapFillReport report = fillGaps(times, values);
  EXPECT_EQ(report.gapsFilled, 1u);
  EXPECT_EQ(report.samplesFilled, 2u);
  for (int i : {5, 6}) {
    EXPECT_NEAR(values[i].x, times[i], 1e-9);
    EXPECT_NEAR(values[i].y, 2.0 * times[i], 1e-9);
    EXPECT_NEAR(values[i].z, -times[i], 1e-9);
  }
}

TEST(GapFill, ContractViolationsThrow) {
  std::vector<double> values{1.0, kNaN, 2.0};
  EXPECT_THROW(fillGaps({0.0, 1.0}, values), std::invalid_argument);
  EXPECT_THROW(fillGaps({0.0, 1.0, 1.0}, values), std::invalid_argument);
  GapFillParams bad;
  bad.maxGap_samples = 0;
  EXPECT_THROW(fillGaps({0.0, 1.0, 2.0}, values, bad), std::invalid_argument);
}

}  // namespace
