// RMS / NRMS / Pearson r between estimated and reference joint angles (paper Table I).
#include <armcap/algo/eval.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace armcap::algo {
namespace {

constexpr double kNaNValue = std::numeric_limits<double>::quiet_NaN();
// Times closer than this are the same instant (1 µs: above the ulp of Unix-time stamps).
constexpr double kTimeTolerance_s = 1e-6;

void checkSeries(const AngleSeriesDeg& s, const char* which) {
  if (s.time_s.size() != s.angles_deg.size()) {
    throw std::invalid_argument(std::string("evaluateAngles: ") + which +
                                " has different numbers of times and angle rows");
  }
  for (std::size_t i = 0; i < s.time_s.size(); ++i) {
    if (!std::isfinite(s.time_s[i]) || (i > 0 && !(s.time_s[i] > s.time_s[i - 1]))) {
      throw std::invalid_argument(std::string("evaluateAngles: ") + which +
                                  " times must be finite and strictly increasing (row " +
                                  std::to_string(i) + ")");
    }
  }
}

/// The estimate's joint `j` at time t by linear interpolation, or NaN when t falls outside
/// it, next to a missing value, or inside an interval longer than maxGap_s.
class EstimateSampler {
 public:
  EstimateSampler(const AngleSeriesDeg& estimate, double maxGap_s)
      : e_(estimate), maxGap_s_(maxGap_s) {}

  double at(double t, std::size_t j) {
    const std::vector<double>& times = e_.time_s;
    if (times.empty() || t < times.front() - kTimeTolerance_s ||
        t > times.back() + kTimeTolerance_s) {
      return kNaNValue;
    }
    // Truth times increase: walk forward from the last position (two-pointer).
    if (i_ > 0 && times[i_] > t + kTimeTolerance_s) i_ = 0;
    while (i_ + 1 < times.size() && times[i_ + 1] <= t + kTimeTolerance_s) ++i_;
    if (std::fabs(t - times[i_]) <= kTimeTolerance_s) return e_.angles_deg[i_][j];
    if (i_ + 1 >= times.size()) return kNaNValue;
    const double interval_s = times[i_ + 1] - times[i_];
    if (interval_s > maxGap_s_) return kNaNValue;
    const double a = e_.angles_deg[i_][j];
    const double b = e_.angles_deg[i_ + 1][j];
    return a + (b - a) * (t - times[i_]) / interval_s;  // NaN if either is missing
  }

 private:
  const AngleSeriesDeg& e_;
  double maxGap_s_;
  std::size_t i_ = 0;
};

}  // namespace

JointAgreement agreement(const std::vector<double>& reference,
                         const std::vector<double>& estimate) {
  if (reference.size() != estimate.size()) {
    throw std::invalid_argument("agreement: reference and estimate differ in size");
  }
  JointAgreement out;
  double sumRef = 0.0, sumEst = 0.0, sumSquaredError = 0.0;
  double minRef = std::numeric_limits<double>::infinity();
  double maxRef = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < reference.size(); ++i) {
    const double r = reference[i];
    const double e = estimate[i];
    if (std::isnan(r) || std::isnan(e)) continue;
    ++out.samples;
    sumRef += r;
    sumEst += e;
    sumSquaredError += (e - r) * (e - r);
    minRef = std::min(minRef, r);
    maxRef = std::max(maxRef, r);
  }
  if (out.samples == 0) {
    out.rms_deg = out.rangeOfMotion_deg = out.nrms_percent = out.pearsonR = kNaNValue;
    return out;
  }
  const double n = static_cast<double>(out.samples);
  out.rms_deg = std::sqrt(sumSquaredError / n);
  out.rangeOfMotion_deg = maxRef - minRef;
  // NRMS: the RMS difference as a percentage of the reference's range of motion.
  out.nrms_percent =
      out.rangeOfMotion_deg > 0.0 ? 100.0 * out.rms_deg / out.rangeOfMotion_deg : kNaNValue;
  // Pearson r, two-pass (centred sums) for accuracy on angles with a large offset.
  const double meanRef = sumRef / n;
  const double meanEst = sumEst / n;
  double covariance = 0.0, varRef = 0.0, varEst = 0.0;
  for (std::size_t i = 0; i < reference.size(); ++i) {
    if (std::isnan(reference[i]) || std::isnan(estimate[i])) continue;
    const double dr = reference[i] - meanRef;
    const double de = estimate[i] - meanEst;
    covariance += dr * de;
    varRef += dr * dr;
    varEst += de * de;
  }
  out.pearsonR = varRef > 0.0 && varEst > 0.0 ? covariance / std::sqrt(varRef * varEst) : kNaNValue;
  return out;
}

EvalResult evaluateAngles(const AngleSeriesDeg& truth, const AngleSeriesDeg& estimate,
                          const EvalParams& params) {
  checkSeries(truth, "truth");
  checkSeries(estimate, "estimate");
  if (!(params.maxEstimateGap_s > 0.0)) {
    throw std::invalid_argument("evaluateAngles: maxEstimateGap_s must be > 0");
  }
  EvalResult result;
  if (truth.time_s.empty() || estimate.time_s.empty()) {
    result.status = EvalStatus::NoOverlap;
    return result;
  }
  result.overlapStart_s = std::max(truth.time_s.front(), estimate.time_s.front());
  result.overlapEnd_s = std::min(truth.time_s.back(), estimate.time_s.back());
  if (result.overlapStart_s > result.overlapEnd_s + kTimeTolerance_s) {
    result.status = EvalStatus::NoOverlap;
    return result;
  }
  std::size_t jointsWithSamples = 0;
  std::array<double, 4> sums{};  // rms, nrms, r, range over the joints with samples
  std::array<std::size_t, 3> finiteCounts{};
  for (std::size_t j = 0; j < 4; ++j) {
    EstimateSampler sampler(estimate, params.maxEstimateGap_s);
    std::vector<double> reference, estimated;
    for (std::size_t i = 0; i < truth.time_s.size(); ++i) {
      const double t = truth.time_s[i];
      if (t < result.overlapStart_s - kTimeTolerance_s) continue;
      if (t > result.overlapEnd_s + kTimeTolerance_s) break;
      reference.push_back(truth.angles_deg[i][j]);
      estimated.push_back(sampler.at(t, j));
    }
    result.joints[j] = agreement(reference, estimated);
    const JointAgreement& a = result.joints[j];
    if (a.samples == 0) continue;
    ++jointsWithSamples;
    result.mean.samples += a.samples;
    const std::array<double, 3> metrics{a.rms_deg, a.nrms_percent, a.pearsonR};
    for (std::size_t m = 0; m < 3; ++m) {
      if (std::isnan(metrics[m])) continue;
      sums[m] += metrics[m];
      ++finiteCounts[m];
    }
    sums[3] += a.rangeOfMotion_deg;
  }
  if (jointsWithSamples == 0) {
    result.status = EvalStatus::NoValidSamples;
    result.mean = result.joints[0];
    return result;
  }
  auto meanOf = [&](std::size_t m) {
    return finiteCounts[m] > 0 ? sums[m] / static_cast<double>(finiteCounts[m]) : kNaNValue;
  };
  result.mean.rms_deg = meanOf(0);
  result.mean.nrms_percent = meanOf(1);
  result.mean.pearsonR = meanOf(2);
  result.mean.rangeOfMotion_deg = sums[3] / static_cast<double>(jointsWithSamples);
  return result;
}

}  // namespace armcap::algo
