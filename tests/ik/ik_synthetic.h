// Synthetic arm motions for the IK tests and benchmark: known angles -> markers in B.
#pragma once

#include <armcap/algo/arm_model.h>
#include <armcap/algo/ik.h>

#include <cmath>
#include <cstddef>
#include <random>
#include <vector>

namespace armcap::testing {

/// A smooth motion within the paper's 90 °/s limit: sums of slow sines (peak speeds
/// 56, 23, 31 and 75 °/s), elbow kept between 30° and 110° so θ3 stays observable.
inline algo::JointAngles smoothMotion(double t_s) {
  using algo::deg2rad;
  const double w = 2 * algo::kPi;
  return {deg2rad(40 + 30 * std::sin(w * 0.3 * t_s)),
          deg2rad(30 + 15 * std::sin(w * 0.25 * t_s + 1.0)),
          deg2rad(10 + 25 * std::sin(w * 0.2 * t_s + 2.0)),
          deg2rad(70 + 40 * std::sin(w * 0.3 * t_s + 0.5))};
}

struct SyntheticTrial {
  algo::IkInput input;
  std::vector<algo::JointAngles> truth_rad;
  std::vector<algo::ArmPoints> truthPoints_m;  ///< P4, P5 relative to the shoulder
};

/// Samples `motion` at rate_Hz for duration_s, puts the shoulder at a fixed point of B
/// (markers are absolute, the IK must subtract it) and adds isotropic Gaussian noise of
/// noise_m per axis to every marker.
template <typename Motion>
SyntheticTrial makeTrial(Motion motion, double duration_s, double rate_Hz, double noise_m,
                         unsigned seed, const algo::ArmLengths& lengths = {},
                         algo::Side side = algo::Side::Right) {
  SyntheticTrial trial;
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_m);
  auto jitter = [&](algo::Vec3 v) {
    if (noise_m > 0) {
      v.x += noise(rng);
      v.y += noise(rng);
      v.z += noise(rng);
    }
    return v;
  };
  const algo::Vec3 shoulder{0.05, 1.30, 0.20};
  const std::size_t n = static_cast<std::size_t>(duration_s * rate_Hz);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = 100.0 + i / rate_Hz;  // the recording's own time base, not 0
    const algo::JointAngles th = motion(t - 100.0);
    const algo::ArmPoints pts = algo::forwardKinematics(th, lengths, side);
    trial.truth_rad.push_back(th);
    trial.truthPoints_m.push_back(pts);
    trial.input.time_s.push_back(t);
    trial.input.shoulder_m.push_back(jitter(shoulder));
    trial.input.elbow_m.push_back(
        jitter({shoulder.x + pts.elbow.x, shoulder.y + pts.elbow.y, shoulder.z + pts.elbow.z}));
    trial.input.hand_m.push_back(
        jitter({shoulder.x + pts.hand.x, shoulder.y + pts.hand.y, shoulder.z + pts.hand.z}));
  }
  return trial;
}

/// RMS error per joint in degrees over samples where `use(i)` holds.
template <typename Use>
std::array<double, 4> rmsErrorDeg(const algo::IkResult& result,
                                  const std::vector<algo::JointAngles>& truth, Use use) {
  std::array<double, 4> sum{0, 0, 0, 0};
  std::size_t count = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (!use(i)) continue;
    ++count;
    for (int j = 0; j < 4; ++j) {
      const double d = algo::rad2deg(result.samples[i].theta_rad[j] - truth[i][j]);
      sum[j] += d * d;
    }
  }
  for (double& s : sum) s = count ? std::sqrt(s / count) : NAN;
  return sum;
}

}  // namespace armcap::testing
