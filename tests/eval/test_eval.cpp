// Unit tests of the Table I metrics: hand-computed RMS, NRMS and Pearson r, time overlap,
// interpolation of the estimate and missing samples.
#include <armcap/algo/eval.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace {

using armcap::algo::agreement;
using armcap::algo::AngleSeriesDeg;
using armcap::algo::EvalParams;
using armcap::algo::EvalResult;
using armcap::algo::EvalStatus;
using armcap::algo::evaluateAngles;
using armcap::algo::JointAgreement;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

TEST(Agreement, HandComputedNumbers) {
  // Errors 1, -1, 2, 0: RMS = sqrt(6 / 4) = 1.2247; range 30 deg -> NRMS 4.0825 %;
  // centred sums: cov 500, var_ref 500, var_est 505 -> r = sqrt(500 / 505) = 0.99504.
  const JointAgreement a = agreement({0, 10, 20, 30}, {1, 9, 22, 30});
  EXPECT_EQ(a.samples, 4u);
  EXPECT_NEAR(a.rms_deg, std::sqrt(1.5), 1e-12);
  EXPECT_NEAR(a.rangeOfMotion_deg, 30.0, 1e-12);
  EXPECT_NEAR(a.nrms_percent, 100.0 * std::sqrt(1.5) / 30.0, 1e-12);
  EXPECT_NEAR(a.pearsonR, std::sqrt(500.0 / 505.0), 1e-12);
}

TEST(Agreement, PairsWithAMissingValueAreSkipped) {
  const JointAgreement a = agreement({0, kNaN, 10, 20, 30, 40}, {1, 5, 9, 22, 30, kNaN});
  EXPECT_EQ(a.samples, 4u);
  EXPECT_NEAR(a.rms_deg, std::sqrt(1.5), 1e-12);
  EXPECT_NEAR(a.rangeOfMotion_deg, 30.0, 1e-12);  // 40 had no estimate: not compared
}

TEST(Agreement, AntiCorrelatedAndConstantSignals) {
  const JointAgreement anti = agreement({0, 1, 2}, {2, 1, 0});
  EXPECT_NEAR(anti.pearsonR, -1.0, 1e-12);
  EXPECT_NEAR(anti.rms_deg, std::sqrt(8.0 / 3.0), 1e-12);
  const JointAgreement flat = agreement({5, 5, 5}, {4, 5, 6});
  EXPECT_TRUE(std::isnan(flat.nrms_percent));  // no range of motion
  EXPECT_TRUE(std::isnan(flat.pearsonR));
  EXPECT_NEAR(flat.rms_deg, std::sqrt(2.0 / 3.0), 1e-12);
  const JointAgreement none = agreement({kNaN}, {1.0});
  EXPECT_EQ(none.samples, 0u);
  EXPECT_TRUE(std::isnan(none.rms_deg));
  EXPECT_THROW(agreement({1.0}, {}), std::invalid_argument);
}

AngleSeriesDeg ramp(double start_s, double end_s, double rate_Hz, double offset_deg) {
  AngleSeriesDeg s;
  for (int i = 0; start_s + i / rate_Hz <= end_s + 1e-9; ++i) {
    const double t = start_s + i / rate_Hz;
    s.time_s.push_back(t);
    // θ1 a 10 deg/s ramp, θ2 = 2 θ1, θ3 constant, θ4 a ramp down.
    s.angles_deg.push_back({10.0 * t + offset_deg, 20.0 * t + offset_deg, 5.0 + offset_deg,
                            90.0 - 10.0 * t + offset_deg});
  }
  return s;
}

TEST(EvaluateAngles, EstimateIsInterpolatedAtTheTruthTimes) {
  // Truth at 10 Hz over 0-2 s, estimate at 30 Hz from 0.01 s, offset by +2 deg: linear
  // interpolation of ramps is exact, so every joint has RMS 2 and r = 1 (θ3: r undefined).
  const AngleSeriesDeg truth = ramp(0.0, 2.0, 10.0, 0.0);
  const AngleSeriesDeg estimate = ramp(0.01, 2.5, 30.0, 2.0);
  const EvalResult r = evaluateAngles(truth, estimate);
  ASSERT_EQ(r.status, EvalStatus::Ok);
  EXPECT_NEAR(r.overlapStart_s, 0.01, 1e-12);
  EXPECT_NEAR(r.overlapEnd_s, 2.0, 1e-12);
  for (int j = 0; j < 4; ++j) {
    EXPECT_EQ(r.joints[j].samples, 20u) << "j=" << j;  // truth 0.1 ... 2.0 s
    EXPECT_NEAR(r.joints[j].rms_deg, 2.0, 1e-9) << "j=" << j;
  }
  EXPECT_NEAR(r.joints[0].rangeOfMotion_deg, 19.0, 1e-9);  // 1 .. 20 deg
  EXPECT_NEAR(r.joints[0].nrms_percent, 100.0 * 2.0 / 19.0, 1e-9);
  EXPECT_NEAR(r.joints[1].nrms_percent, 100.0 * 2.0 / 38.0, 1e-9);
  EXPECT_NEAR(r.joints[0].pearsonR, 1.0, 1e-12);
  EXPECT_NEAR(r.joints[3].pearsonR, 1.0, 1e-12);
  EXPECT_TRUE(std::isnan(r.joints[2].pearsonR));
  EXPECT_TRUE(std::isnan(r.joints[2].nrms_percent));
  // The mean skips the undefined values: NRMS over 3 joints, r over 3 joints.
  EXPECT_NEAR(r.mean.rms_deg, 2.0, 1e-9);
  EXPECT_NEAR(r.mean.nrms_percent, (200.0 / 19 + 200.0 / 38 + 200.0 / 19) / 3.0, 1e-9);
  EXPECT_NEAR(r.mean.pearsonR, 1.0, 1e-12);
  EXPECT_EQ(r.mean.samples, 80u);
}

TEST(EvaluateAngles, MissingSamplesAndLongEstimateGapsAreSkipped) {
  const AngleSeriesDeg truth = ramp(0.0, 1.0, 10.0, 0.0);  // 11 samples
  AngleSeriesDeg estimate = ramp(0.0, 1.0, 30.0, 0.0);     // 31 samples
  estimate.angles_deg[15][0] = kNaN;                       // t = 0.5: truth 0.5 has no θ1 estimate
  AngleSeriesDeg truthWithHole = truth;
  truthWithHole.angles_deg[2][1] = kNaN;  // truth θ2 missing at 0.2 s
  EvalResult r = evaluateAngles(truthWithHole, estimate);
  EXPECT_EQ(r.joints[0].samples, 10u);
  EXPECT_EQ(r.joints[1].samples, 10u);
  EXPECT_EQ(r.joints[3].samples, 11u);
  EXPECT_NEAR(r.joints[0].rms_deg, 0.0, 1e-9);

  // Estimate rows 0.3-0.7 s absent (a .mot leaves unestimated rows out): a 0.4 s interval.
  AngleSeriesDeg sparse;
  for (std::size_t i = 0; i < estimate.time_s.size(); ++i) {
    const double t = estimate.time_s[i];
    if (t > 0.3 + 1e-9 && t < 0.7 - 1e-9) continue;
    sparse.time_s.push_back(t);
    sparse.angles_deg.push_back(estimate.angles_deg[i]);
  }
  r = evaluateAngles(truth, sparse);
  EXPECT_EQ(r.joints[3].samples, 8u);  // 0.4, 0.5, 0.6 not bridged
  EvalParams lenient;
  lenient.maxEstimateGap_s = 0.5;
  EXPECT_EQ(evaluateAngles(truth, sparse, lenient).joints[3].samples, 11u);
}

TEST(EvaluateAngles, NoOverlapAndNoValidSamplesAreStatuses) {
  const AngleSeriesDeg truth = ramp(0.0, 1.0, 10.0, 0.0);
  EXPECT_EQ(evaluateAngles(truth, ramp(1.5, 2.0, 30.0, 0.0)).status, EvalStatus::NoOverlap);
  EXPECT_EQ(evaluateAngles(truth, AngleSeriesDeg{}).status, EvalStatus::NoOverlap);
  AngleSeriesDeg blank = ramp(0.0, 1.0, 30.0, 0.0);
  for (auto& row : blank.angles_deg) row = {kNaN, kNaN, kNaN, kNaN};
  EXPECT_EQ(evaluateAngles(truth, blank).status, EvalStatus::NoValidSamples);
  // Touching spans overlap in one sample.
  const EvalResult touching = evaluateAngles(truth, ramp(1.0, 2.0, 30.0, 0.0));
  EXPECT_EQ(touching.status, EvalStatus::Ok);
  EXPECT_EQ(touching.joints[0].samples, 1u);
}

TEST(EvaluateAngles, ContractViolationsThrow) {
  AngleSeriesDeg bad = ramp(0.0, 1.0, 10.0, 0.0);
  bad.time_s[3] = bad.time_s[2];
  EXPECT_THROW(evaluateAngles(bad, ramp(0.0, 1.0, 10.0, 0.0)), std::invalid_argument);
  AngleSeriesDeg uneven = ramp(0.0, 1.0, 10.0, 0.0);
  uneven.angles_deg.pop_back();
  EXPECT_THROW(evaluateAngles(ramp(0.0, 1.0, 10.0, 0.0), uneven), std::invalid_argument);
  EvalParams zero;
  zero.maxEstimateGap_s = 0.0;
  EXPECT_THROW(evaluateAngles(ramp(0, 1, 10, 0), ramp(0, 1, 10, 0), zero), std::invalid_argument);
}

}  // namespace
