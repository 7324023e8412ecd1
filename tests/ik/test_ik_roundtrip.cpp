// Round trip: known angles -> forward kinematics -> markers (+ noise) -> IK -> angles.
#include "ik_synthetic.h"

#include <gtest/gtest.h>

#include <cstdio>

namespace armcap {
namespace {

using algo::deg2rad;
using testing::makeTrial;
using testing::rmsErrorDeg;
using testing::smoothMotion;

auto all = [](std::size_t) { return true; };

TEST(IkRoundTrip, NoiseFreeMarkersGiveTheAnglesBack) {
  const auto trial = makeTrial(smoothMotion, 10.0, 30.0, 0.0, 1);
  const algo::IkResult r = algo::solveIk(trial.input, algo::IkSettings{});
  const auto rms = rmsErrorDeg(r, trial.truth_rad, all);
  std::printf("noise-free RMS (deg): %.4f %.4f %.4f %.4f, status %s, windows %zu\n", rms[0], rms[1],
              rms[2], rms[3], algo::toString(r.report.status), r.report.windows.size());
  for (double e : rms) EXPECT_LT(e, 0.1);
  EXPECT_LT(r.report.handResidualMax_m, 1e-3);
  EXPECT_FALSE(r.report.velocityLimitRaised);
  EXPECT_EQ(r.report.estimatedSamples, trial.truth_rad.size());
}

TEST(IkRoundTrip, FourMillimetreNoiseStaysWithinTwoDegrees) {
  const auto trial = makeTrial(smoothMotion, 10.0, 30.0, 0.004, 7);
  const algo::IkResult r = algo::solveIk(trial.input, algo::IkSettings{});
  const auto rms = rmsErrorDeg(r, trial.truth_rad, all);
  std::printf(
      "4 mm noise RMS (deg): %.3f %.3f %.3f %.3f; residual RMS elbow %.1f hand %.1f mm; "
      "(2c) active at %zu samples, windows %zu, sweeps %d\n",
      rms[0], rms[1], rms[2], rms[3], 1e3 * r.report.elbowResidualRms_m,
      1e3 * r.report.handResidualRms_m, r.report.velocityLimitActiveSamples,
      r.report.windows.size(), r.report.sweeps);
  for (double e : rms) EXPECT_LT(e, 2.0);
  // The residual of a 4 mm-per-axis noise is about sqrt(3)·4 = 6.9 mm minus what the fit absorbs.
  EXPECT_GT(r.report.handResidualRms_m, 0.004);
  EXPECT_LT(r.report.handResidualRms_m, 0.008);
}

}  // namespace
}  // namespace armcap
