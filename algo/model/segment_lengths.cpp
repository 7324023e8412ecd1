// Segment lengths from marker data: median with MAD-based outlier rejection.
#include <armcap/algo/segment_lengths.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace armcap::algo {

namespace {

// 1/Φ⁻¹(3/4): makes the MAD a consistent estimator of the standard deviation of a normal.
constexpr double kMadToSigma = 1.4826;

double median(std::vector<double> values) {
  const std::size_t n = values.size();
  const auto mid = values.begin() + static_cast<std::ptrdiff_t>(n / 2);
  std::nth_element(values.begin(), mid, values.end());
  if (n % 2 == 1) return *mid;
  const double upper = *mid;
  const double lower = *std::max_element(values.begin(), mid);
  return 0.5 * (lower + upper);
}

double distance(const Vec3& a, const Vec3& b) {
  return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) +
                   (a.z - b.z) * (a.z - b.z));
}

std::vector<double> distances(const std::vector<Vec3>& from, const std::vector<Vec3>& to) {
  std::vector<double> out(from.size(), kNaN);
  for (std::size_t t = 0; t < from.size(); ++t) {
    if (!isMissing(from[t]) && !isMissing(to[t])) out[t] = distance(from[t], to[t]);
  }
  return out;
}

void checkMeasured(double value, const char* name) {
  if (std::isnan(value)) return;
  if (!std::isfinite(value) || value <= 0.0) {
    throw std::invalid_argument(std::string("resolveSegmentLengths: ") + name +
                                " must be NaN (not given) or a length > 0 m, got " +
                                std::to_string(value));
  }
}

SegmentLengthEstimate resolveOne(const std::vector<double>& distances_m, double measured_m,
                                 double fallback_m, const SegmentLengthParameters& parameters) {
  SegmentLengthEstimate estimate = robustLength(distances_m, parameters.outlierThreshold_sigma);
  if (!std::isnan(measured_m)) {
    estimate.length_m = measured_m;
    estimate.source = LengthSource::Measured;
  } else if (estimate.validSamples >= parameters.minValidSamples &&
             std::isfinite(estimate.estimated_m) && estimate.estimated_m > 0.0) {
    estimate.length_m = estimate.estimated_m;
    estimate.source = LengthSource::Estimated;
  } else {
    estimate.length_m = fallback_m;
    estimate.source = LengthSource::Fallback;
  }
  return estimate;
}

}  // namespace

SegmentLengthEstimate robustLength(const std::vector<double>& distances_m,
                                   double outlierThreshold_sigma) {
  SegmentLengthEstimate estimate;
  std::vector<double> valid;
  valid.reserve(distances_m.size());
  for (double d : distances_m) {
    if (std::isfinite(d)) valid.push_back(d);
  }
  estimate.validSamples = static_cast<int>(valid.size());
  if (valid.empty()) return estimate;

  const double centre = median(valid);
  std::vector<double> deviations(valid.size());
  for (std::size_t i = 0; i < valid.size(); ++i) deviations[i] = std::abs(valid[i] - centre);
  const double sigma = kMadToSigma * median(deviations);
  // With MAD = 0 (over half the samples identical) only those identical values are kept.
  const double limit = outlierThreshold_sigma * sigma;

  std::vector<double> inliers;
  inliers.reserve(valid.size());
  for (double d : valid) {
    if (std::abs(d - centre) <= limit) inliers.push_back(d);
  }
  estimate.usedSamples = static_cast<int>(inliers.size());
  estimate.rejectedSamples = estimate.validSamples - estimate.usedSamples;
  estimate.estimated_m = median(inliers);
  for (std::size_t i = 0; i < inliers.size(); ++i) {
    inliers[i] = std::abs(inliers[i] - estimate.estimated_m);
  }
  estimate.spread_m = kMadToSigma * median(inliers);
  return estimate;
}

SegmentLengths resolveSegmentLengths(const std::vector<Vec3>& shoulder,
                                     const std::vector<Vec3>& elbow, const std::vector<Vec3>& hand,
                                     double measuredUpperArm_m, double measuredForearm_m,
                                     const SegmentLengthParameters& parameters) {
  if (shoulder.size() != elbow.size() || elbow.size() != hand.size()) {
    throw std::invalid_argument(
        "resolveSegmentLengths: shoulder, elbow and hand series must have one sample each per "
        "time step, got " +
        std::to_string(shoulder.size()) + ", " + std::to_string(elbow.size()) + " and " +
        std::to_string(hand.size()));
  }
  checkMeasured(measuredUpperArm_m, "measuredUpperArm_m");
  checkMeasured(measuredForearm_m, "measuredForearm_m");

  SegmentLengths out;
  out.upperArm = resolveOne(distances(shoulder, elbow), measuredUpperArm_m,
                            parameters.fallback.upperArm_m, parameters);
  out.forearm = resolveOne(distances(elbow, hand), measuredForearm_m, parameters.fallback.forearm_m,
                           parameters);
  out.lengths = {out.upperArm.length_m, out.forearm.length_m};
  return out;
}

}  // namespace armcap::algo
