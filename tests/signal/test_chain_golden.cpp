// Golden test: the whole signal chain on real Vicon markers with occlusions (pyomeca trial,
// 100 Hz -> 30 Hz) against a numpy/scipy re-implementation (chain_reference.inc).
#include <armcap/algo/signal.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace {

using armcap::algo::ConditionedMarkers;
using armcap::algo::conditionMarkers;
using armcap::algo::isMissing;
using armcap::algo::kNaN;
using armcap::algo::Vec3;

struct ChainReferenceCase {
  const char* marker;
  double gridStart_s;
  std::size_t gridCount;
  std::size_t gapsFilled;
  std::size_t samplesFilled;
  std::vector<std::pair<std::size_t, std::size_t>> occlusions;  // first, last index
  std::vector<double> time_s;
  std::vector<Vec3> input_m;
  std::vector<Vec3> output_m;
};

#include "chain_reference.inc"

// Natural splines and filtfilt computed by different code: agreement to 1e-8 m (0.01 µm)
// on positions of about 1 m is far below anything physical and far above rounding.
constexpr double kTolerance_m = 1e-8;

class ChainGolden : public ::testing::TestWithParam<std::size_t> {};

TEST_P(ChainGolden, RealMarkersMatchTheScipyChain) {
  const ChainReferenceCase& ref = kChainReference[GetParam()];
  const ConditionedMarkers out = conditionMarkers(ref.time_s, {ref.input_m});
  EXPECT_DOUBLE_EQ(out.grid.start_s, ref.gridStart_s) << ref.marker;
  ASSERT_EQ(out.grid.count, ref.gridCount) << ref.marker;
  EXPECT_EQ(out.gapFill[0].gapsFilled, ref.gapsFilled) << ref.marker;
  EXPECT_EQ(out.gapFill[0].samplesFilled, ref.samplesFilled) << ref.marker;
  ASSERT_EQ(out.gapFill[0].occlusions.size(), ref.occlusions.size()) << ref.marker;
  for (std::size_t i = 0; i < ref.occlusions.size(); ++i) {
    EXPECT_EQ(out.gapFill[0].occlusions[i].firstIndex, ref.occlusions[i].first);
    EXPECT_EQ(out.gapFill[0].occlusions[i].lastIndex, ref.occlusions[i].second);
  }
  const std::vector<Vec3>& y = out.markers[0];
  double worst_m = 0.0;
  for (std::size_t k = 0; k < ref.gridCount; ++k) {
    ASSERT_EQ(isMissing(y[k]), isMissing(ref.output_m[k])) << ref.marker << " k=" << k;
    if (isMissing(y[k])) continue;
    worst_m =
        std::max({worst_m, std::fabs(y[k].x - ref.output_m[k].x),
                  std::fabs(y[k].y - ref.output_m[k].y), std::fabs(y[k].z - ref.output_m[k].z)});
  }
  RecordProperty("worst_m", std::to_string(worst_m * 1e12) + " pm");
  EXPECT_LT(worst_m, kTolerance_m) << ref.marker;
}

INSTANTIATE_TEST_SUITE_P(PyomecaVicon, ChainGolden,
                         ::testing::Range<std::size_t>(0, std::size(kChainReference)));

TEST(ChainGoldenData, CoversFilledGapsAndOcclusions) {
  // The three markers were picked so that the chain meets both kinds of gap.
  std::size_t filled = 0, occlusions = 0;
  for (const ChainReferenceCase& c : kChainReference) {
    filled += c.gapsFilled;
    occlusions += c.occlusions.size();
  }
  EXPECT_GE(filled, 5u);
  EXPECT_GE(occlusions, 2u);
}

}  // namespace
