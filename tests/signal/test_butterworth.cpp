// Golden tests: Butterworth design and zero-phase filtering against scipy's numbers
// (tests/signal/butter_reference.inc, written by tests/signal/make_reference.py).
#include <armcap/algo/signal.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace {

using armcap::algo::designButterworthLowPass;
using armcap::algo::FilterReport;
using armcap::algo::filtfilt;
using armcap::algo::IirCoefficients;
using armcap::algo::kMissingVec3;
using armcap::algo::kNaN;
using armcap::algo::Vec3;

struct ButterReferenceCase {
  const char* label;
  int order;
  double cutoff_Hz;
  double rate_Hz;
  std::vector<double> b, a;
  std::vector<double> input, output;
};

#include "butter_reference.inc"

// Tolerances: coefficients relative 1e-9 (plus 1e-14 absolute for values near zero);
// outputs 1e-8 of the signal's peak amplitude (pointwise relative error means nothing at
// zero crossings).
constexpr double kCoefficientRelTol = 1e-9;
constexpr double kOutputRelTol = 1e-8;

double peak(const std::vector<double>& x) {
  double m = 0.0;
  for (double v : x) {
    if (!std::isnan(v)) m = std::max(m, std::fabs(v));
  }
  return m;
}

class ButterworthGolden : public ::testing::TestWithParam<std::size_t> {};

TEST_P(ButterworthGolden, CoefficientsMatchScipyButter) {
  const ButterReferenceCase& ref = kButterReference[GetParam()];
  const IirCoefficients f = designButterworthLowPass(ref.order, ref.cutoff_Hz, ref.rate_Hz);
  ASSERT_EQ(f.b.size(), ref.b.size());
  ASSERT_EQ(f.a.size(), ref.a.size());
  for (std::size_t i = 0; i < f.b.size(); ++i) {
    EXPECT_NEAR(f.b[i], ref.b[i], kCoefficientRelTol * std::fabs(ref.b[i]) + 1e-14)
        << ref.label << " b[" << i << "]";
    EXPECT_NEAR(f.a[i], ref.a[i], kCoefficientRelTol * std::fabs(ref.a[i]) + 1e-14)
        << ref.label << " a[" << i << "]";
  }
}

TEST_P(ButterworthGolden, OutputMatchesScipyFiltfilt) {
  const ButterReferenceCase& ref = kButterReference[GetParam()];
  const IirCoefficients f = designButterworthLowPass(ref.order, ref.cutoff_Hz, ref.rate_Hz);
  std::vector<double> y = ref.input;
  filtfilt(f, y);
  const double tolerance = kOutputRelTol * peak(ref.input);
  ASSERT_EQ(y.size(), ref.output.size());
  for (std::size_t i = 0; i < y.size(); ++i) {
    if (std::isnan(ref.output[i])) {
      EXPECT_TRUE(std::isnan(y[i])) << ref.label << " i=" << i << ": NaN must stay NaN";
    } else {
      EXPECT_NEAR(y[i], ref.output[i], tolerance)
          << ref.label << " order " << ref.order << " cutoff " << ref.cutoff_Hz << " i=" << i;
    }
  }
}

TEST_P(ButterworthGolden, Vec3AxesAreFilteredLikeScalars) {
  const ButterReferenceCase& ref = kButterReference[GetParam()];
  const IirCoefficients f = designButterworthLowPass(ref.order, ref.cutoff_Hz, ref.rate_Hz);
  std::vector<Vec3> v;
  for (double x : ref.input) v.push_back(std::isnan(x) ? kMissingVec3 : Vec3{x, -2.0 * x, x + 1.0});
  filtfilt(f, v);
  const double tolerance = kOutputRelTol * (peak(ref.input) * 2.0 + 1.0);
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (std::isnan(ref.output[i])) continue;
    EXPECT_NEAR(v[i].x, ref.output[i], tolerance);
    EXPECT_NEAR(v[i].y, -2.0 * ref.output[i], tolerance);  // linear filter
    EXPECT_NEAR(v[i].z, ref.output[i] + 1.0, tolerance);   // unit DC gain
  }
}

INSTANTIATE_TEST_SUITE_P(Scipy, ButterworthGolden,
                         ::testing::Range<std::size_t>(0, std::size(kButterReference)));

TEST(Butterworth, ReferenceCoversTheRequiredCases) {
  // Orders 2 and 4 x cutoffs 3, 6, 10 Hz at 30 Hz, and 100 Hz data, must all be present.
  for (int order : {2, 4}) {
    for (double cutoff : {3.0, 6.0, 10.0}) {
      const bool found =
          std::any_of(std::begin(kButterReference), std::end(kButterReference),
                      [&](const ButterReferenceCase& c) {
                        return c.order == order && c.cutoff_Hz == cutoff && c.rate_Hz == 30.0;
                      });
      EXPECT_TRUE(found) << "order " << order << " cutoff " << cutoff;
    }
  }
  EXPECT_GE(std::count_if(std::begin(kButterReference), std::end(kButterReference),
                          [](const ButterReferenceCase& c) { return c.rate_Hz == 100.0; }),
            4);
}

TEST(Butterworth, ReportCountsRunsAroundMissingSamples) {
  const IirCoefficients f = designButterworthLowPass(4, 6.0, 30.0);  // pad length 15
  std::vector<double> x(80, 1.0);
  for (int i = 19; i < 24; ++i) x[i] = kNaN;  // runs: 0..18 (19), 24..38 (15), 40 (1), 42..79
  x[39] = kNaN;
  x[41] = kNaN;
  const FilterReport report = filtfilt(f, x);
  EXPECT_EQ(report.runsFiltered, 2u);  // 19 and 38 samples > 15
  EXPECT_EQ(report.shortRuns, 1u);     // 15 samples: padded with 14
  EXPECT_EQ(report.singleSamples, 1u);
  for (double v : x) {
    if (!std::isnan(v)) {
      EXPECT_NEAR(v, 1.0, 1e-12);  // a constant passes unchanged
    }
  }
}

TEST(Butterworth, DcGainIsOneAndNyquistIsBlocked) {
  for (int order : {1, 2, 3, 4, 6, 8}) {
    const IirCoefficients f = designButterworthLowPass(order, 6.0, 30.0);
    double sumB = 0, sumA = 0, altB = 0, altA = 0;
    for (std::size_t i = 0; i < f.b.size(); ++i) {
      sumB += f.b[i];
      sumA += f.a[i];
      altB += (i % 2 ? -1.0 : 1.0) * f.b[i];
      altA += (i % 2 ? -1.0 : 1.0) * f.a[i];
    }
    EXPECT_NEAR(sumB / sumA, 1.0, 1e-12) << "order " << order;  // H(z=1)
    EXPECT_NEAR(altB / altA, 0.0, 1e-12) << "order " << order;  // H(z=-1)
  }
}

TEST(Butterworth, BadParametersThrow) {
  EXPECT_THROW(designButterworthLowPass(0, 6.0, 30.0), std::invalid_argument);
  EXPECT_THROW(designButterworthLowPass(13, 6.0, 30.0), std::invalid_argument);
  EXPECT_THROW(designButterworthLowPass(2, 15.0, 30.0), std::invalid_argument);
  EXPECT_THROW(designButterworthLowPass(2, 0.0, 30.0), std::invalid_argument);
  EXPECT_THROW(designButterworthLowPass(2, kNaN, 30.0), std::invalid_argument);
  std::vector<double> x{1.0, 2.0, 3.0};
  EXPECT_THROW(filtfilt(IirCoefficients{{1.0}, {1.0}}, x), std::invalid_argument);
  EXPECT_THROW(filtfilt(IirCoefficients{{1.0, 1.0}, {2.0, 0.5}}, x), std::invalid_argument);
}

}  // namespace
