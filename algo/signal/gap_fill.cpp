// Cubic-spline filling of short gaps in a sampled series (paper II.B: "cubic splines gap
// filling ... over missing data lasting for less than 5 samples").
#include <armcap/algo/signal.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace armcap::algo {
namespace {

bool missing(double v) { return std::isnan(v); }
bool missing(const Vec3& v) { return isMissing(v); }

void checkInputs(const std::vector<double>& times_s, std::size_t valueCount,
                 const GapFillParams& params) {
  if (times_s.size() != valueCount) {
    throw std::invalid_argument("fillGaps: " + std::to_string(times_s.size()) + " times but " +
                                std::to_string(valueCount) + " values");
  }
  if (params.maxGap_samples < 1 || params.supportSamples < 1) {
    throw std::invalid_argument("fillGaps: maxGap_samples and supportSamples must be >= 1");
  }
  for (std::size_t i = 1; i < times_s.size(); ++i) {
    if (!(times_s[i] > times_s[i - 1])) {
      throw std::invalid_argument("fillGaps: times must increase strictly (sample " +
                                  std::to_string(i) + ")");
    }
  }
}

/// Natural cubic spline through (x, y), x strictly increasing, n >= 2. Second derivatives
/// from the tridiagonal system with M0 = M(n-1) = 0, solved by the Thomas algorithm.
class NaturalSpline {
 public:
  NaturalSpline(const std::vector<double>& x, const std::vector<double>& y)
      : x_(x), y_(y), m_(x.size(), 0.0) {
    const std::size_t n = x.size();
    if (n < 3) return;  // two knots: a straight line (M = 0)
    std::vector<double> diag(n, 1.0), upper(n, 0.0), rhs(n, 0.0);
    for (std::size_t i = 1; i + 1 < n; ++i) {
      const double hPrev = x[i] - x[i - 1];
      const double hNext = x[i + 1] - x[i];
      const double lower = hPrev;
      diag[i] = 2.0 * (hPrev + hNext);
      upper[i] = hNext;
      rhs[i] = 6.0 * ((y[i + 1] - y[i]) / hNext - (y[i] - y[i - 1]) / hPrev);
      // Forward elimination against row i-1 (row 0 is the identity M0 = 0).
      const double factor = lower / diag[i - 1];
      diag[i] -= factor * upper[i - 1];
      rhs[i] -= factor * rhs[i - 1];
    }
    for (std::size_t i = n - 2; i >= 1; --i) {
      m_[i] = (rhs[i] - upper[i] * m_[i + 1]) / diag[i];
    }
  }

  double operator()(double t) const {
    std::size_t k = 0;
    while (k + 2 < x_.size() && t > x_[k + 1]) ++k;
    const double h = x_[k + 1] - x_[k];
    const double a = (x_[k + 1] - t) / h;
    const double b = (t - x_[k]) / h;
    return a * y_[k] + b * y_[k + 1] +
           ((a * a * a - a) * m_[k] + (b * b * b - b) * m_[k + 1]) * h * h / 6.0;
  }

 private:
  std::vector<double> x_, y_, m_;
};

template <typename T>
std::vector<double> component(const std::vector<T>& knots, int axis) {
  std::vector<double> out(knots.size());
  for (std::size_t i = 0; i < knots.size(); ++i) {
    if constexpr (std::is_same_v<T, double>) {
      out[i] = knots[i];
    } else {
      out[i] = axis == 0 ? knots[i].x : axis == 1 ? knots[i].y : knots[i].z;
    }
  }
  return out;
}

template <typename T>
GapFillReport fillGapsImpl(const std::vector<double>& times_s, std::vector<T>& values,
                           const GapFillParams& params) {
  checkInputs(times_s, values.size(), params);
  GapFillReport report;
  const std::size_t n = values.size();
  std::vector<bool> valid(n);  // validity before filling: knots never include filled samples
  for (std::size_t i = 0; i < n; ++i) valid[i] = !missing(values[i]);
  const std::size_t support = static_cast<std::size_t>(params.supportSamples);

  std::size_t i = 0;
  while (i < n) {
    if (valid[i]) {
      ++i;
      continue;
    }
    const std::size_t first = i;
    while (i < n && !valid[i]) ++i;
    const std::size_t last = i - 1;
    const bool atEdge = first == 0 || i == n;
    const std::size_t length = last - first + 1;
    if (atEdge || length >= static_cast<std::size_t>(params.maxGap_samples)) {
      report.occlusions.push_back({first, last, times_s[first], times_s[last], atEdge});
      continue;
    }
    // Knots: up to `support` valid samples before and after the gap, nearest first.
    std::vector<double> knotTimes;
    std::vector<T> knotValues;
    std::vector<std::size_t> before;
    for (std::size_t j = first; j-- > 0 && before.size() < support;) {
      if (valid[j]) before.push_back(j);
    }
    for (auto it = before.rbegin(); it != before.rend(); ++it) {
      knotTimes.push_back(times_s[*it]);
      knotValues.push_back(values[*it]);
    }
    std::size_t after = 0;
    for (std::size_t j = last + 1; j < n && after < support; ++j) {
      if (!valid[j]) continue;
      knotTimes.push_back(times_s[j]);
      knotValues.push_back(values[j]);
      ++after;
    }
    constexpr int kAxes = std::is_same_v<T, double> ? 1 : 3;
    for (int axis = 0; axis < kAxes; ++axis) {
      const NaturalSpline spline(knotTimes, component(knotValues, axis));
      for (std::size_t j = first; j <= last; ++j) {
        const double v = spline(times_s[j]);
        if constexpr (std::is_same_v<T, double>) {
          values[j] = v;
        } else {
          (axis == 0 ? values[j].x : axis == 1 ? values[j].y : values[j].z) = v;
        }
      }
    }
    ++report.gapsFilled;
    report.samplesFilled += length;
  }
  return report;
}

}  // namespace

GapFillReport fillGaps(const std::vector<double>& times_s, std::vector<double>& values,
                       const GapFillParams& params) {
  return fillGapsImpl(times_s, values, params);
}

GapFillReport fillGaps(const std::vector<double>& times_s, std::vector<Vec3>& values,
                       const GapFillParams& params) {
  return fillGapsImpl(times_s, values, params);
}

}  // namespace armcap::algo
