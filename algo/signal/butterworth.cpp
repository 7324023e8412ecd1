// Butterworth low-pass design (bilinear transform, pre-warped) and zero-phase filtering,
// numerically the same as scipy.signal.butter and scipy.signal.filtfilt(padtype='odd').
#include <armcap/algo/signal.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <stdexcept>
#include <string>

namespace armcap::algo {
namespace {

using Complex = std::complex<double>;

/// Coefficients of prod(z - root), descending powers (numpy.poly).
std::vector<Complex> polyFromRoots(const std::vector<Complex>& roots) {
  std::vector<Complex> c{1.0};
  for (const Complex& r : roots) {
    std::vector<Complex> next(c.size() + 1, 0.0);
    for (std::size_t i = 0; i < c.size(); ++i) {
      next[i] += c[i];
      next[i + 1] -= r * c[i];
    }
    c = std::move(next);
  }
  return c;
}

/// Solves the small dense system m x = rhs (n x n, row-major) by Gaussian elimination with
/// partial pivoting; n <= 12 here, so no library is needed.
std::vector<double> solveDense(std::vector<double> m, std::vector<double> rhs) {
  const std::size_t n = rhs.size();
  for (std::size_t col = 0; col < n; ++col) {
    std::size_t pivot = col;
    for (std::size_t r = col + 1; r < n; ++r) {
      if (std::fabs(m[r * n + col]) > std::fabs(m[pivot * n + col])) pivot = r;
    }
    if (pivot != col) {
      for (std::size_t c = 0; c < n; ++c) std::swap(m[col * n + c], m[pivot * n + c]);
      std::swap(rhs[col], rhs[pivot]);
    }
    for (std::size_t r = col + 1; r < n; ++r) {
      const double factor = m[r * n + col] / m[col * n + col];
      for (std::size_t c = col; c < n; ++c) m[r * n + c] -= factor * m[col * n + c];
      rhs[r] -= factor * rhs[col];
    }
  }
  std::vector<double> x(n);
  for (std::size_t r = n; r-- > 0;) {
    double sum = rhs[r];
    for (std::size_t c = r + 1; c < n; ++c) sum -= m[r * n + c] * x[c];
    x[r] = sum / m[r * n + r];
  }
  return x;
}

/// Steady-state initial conditions of lfilter for a unit step, like scipy.signal.lfilter_zi:
/// solve (I - A^T) zi = b[1:] - a[1:] b[0], A the companion matrix of a.
std::vector<double> lfilterZi(const std::vector<double>& b, const std::vector<double>& a) {
  const std::size_t n = a.size() - 1;
  std::vector<double> iMinusAt(n * n, 0.0);
  for (std::size_t r = 0; r < n; ++r) {
    iMinusAt[r * n + r] = 1.0;
    // companion(a): row 0 = -a[1:], ones on the subdiagonal; we need its transpose.
    iMinusAt[r * n + 0] -= -a[r + 1];
    if (r + 1 < n) iMinusAt[r * n + r + 1] -= 1.0;
  }
  std::vector<double> rhs(n);
  for (std::size_t i = 0; i < n; ++i) rhs[i] = b[i + 1] - a[i + 1] * b[0];
  return solveDense(std::move(iMinusAt), std::move(rhs));
}

/// Direct form II transposed (scipy.signal.lfilter), state z updated in place.
void lfilterInPlace(const std::vector<double>& b, const std::vector<double>& a,
                    std::vector<double>& x, std::vector<double> z) {
  const std::size_t n = a.size() - 1;
  for (double& sample : x) {
    const double in = sample;
    const double out = b[0] * in + z[0];
    for (std::size_t i = 0; i + 1 < n; ++i) z[i] = b[i + 1] * in + z[i + 1] - a[i + 1] * out;
    z[n - 1] = b[n] * in - a[n] * out;
    sample = out;
  }
}

/// filtfilt of one finite run with odd extension of padLength samples each side.
void filtfiltRun(const IirCoefficients& f, const std::vector<double>& zi, double* run,
                 std::size_t length, std::size_t padLength) {
  std::vector<double> ext(length + 2 * padLength);
  for (std::size_t i = 0; i < padLength; ++i) {
    ext[i] = 2.0 * run[0] - run[padLength - i];
    ext[padLength + length + i] = 2.0 * run[length - 1] - run[length - 2 - i];
  }
  std::copy(run, run + length, ext.begin() + static_cast<std::ptrdiff_t>(padLength));
  std::vector<double> z(zi.size());
  for (std::size_t i = 0; i < zi.size(); ++i) z[i] = zi[i] * ext.front();
  lfilterInPlace(f.b, f.a, ext, z);
  std::reverse(ext.begin(), ext.end());
  for (std::size_t i = 0; i < zi.size(); ++i) z[i] = zi[i] * ext.front();
  lfilterInPlace(f.b, f.a, ext, z);
  std::reverse(ext.begin(), ext.end());
  std::copy(ext.begin() + static_cast<std::ptrdiff_t>(padLength),
            ext.begin() + static_cast<std::ptrdiff_t>(padLength + length), run);
}

void checkFilter(const IirCoefficients& f) {
  if (f.a.size() < 2 || f.b.size() != f.a.size() || f.a[0] != 1.0) {
    throw std::invalid_argument(
        "filtfilt: need b and a of equal length >= 2 with a[0] = 1 "
        "(use designButterworthLowPass)");
  }
}

/// Filters every contiguous finite run of `series` (stride apart in memory).
void filtfiltSeries(const IirCoefficients& f, const std::vector<double>& zi, double* data,
                    std::size_t count, FilterReport* report) {
  const std::size_t fullPad = 3 * f.a.size();  // scipy: 3 * max(len(a), len(b))
  std::size_t i = 0;
  while (i < count) {
    if (std::isnan(data[i])) {
      ++i;
      continue;
    }
    const std::size_t first = i;
    while (i < count && !std::isnan(data[i])) ++i;
    const std::size_t length = i - first;
    if (length == 1) {
      if (report) ++report->singleSamples;
      continue;
    }
    const std::size_t pad = length > fullPad ? fullPad : length - 1;
    if (report) ++(length > fullPad ? report->runsFiltered : report->shortRuns);
    filtfiltRun(f, zi, data + first, length, pad);
  }
}

}  // namespace

IirCoefficients designButterworthLowPass(int order, double cutoff_Hz, double sampleRate_Hz) {
  if (order < 1 || order > 12) {
    throw std::invalid_argument("designButterworthLowPass: order must be 1..12, got " +
                                std::to_string(order));
  }
  if (!(sampleRate_Hz > 0.0) || !(cutoff_Hz > 0.0) || !(cutoff_Hz < sampleRate_Hz / 2.0)) {
    throw std::invalid_argument("designButterworthLowPass: need 0 < cutoff_Hz (" +
                                std::to_string(cutoff_Hz) + ") < Nyquist (" +
                                std::to_string(sampleRate_Hz / 2.0) + ")");
  }
  // Analogue prototype (scipy buttap): poles on the unit circle's left half, gain 1.
  const int n = order;
  std::vector<Complex> poles;
  for (int m = -n + 1; m < n; m += 2) {
    poles.push_back(-std::exp(Complex(0.0, kPi * m / (2.0 * n))));
  }
  // Pre-warp so that the digital -3 dB point lands on cutoff_Hz: with the normalised
  // frequency Wn = 2 fc / fs and scipy's internal fs = 2, warped = 4 tan(pi Wn / 2).
  const double wn = 2.0 * cutoff_Hz / sampleRate_Hz;
  const double warped = 4.0 * std::tan(kPi * wn / 2.0);
  double gain = std::pow(warped, n);  // lp2lp_zpk: k * wo^(poles - zeros)
  for (Complex& p : poles) p *= warped;
  // Bilinear transform (bilinear_zpk, fs2 = 4): s -> z, the N zeros at infinity go to -1.
  Complex denominator = 1.0;
  std::vector<Complex> digitalPoles;
  for (const Complex& p : poles) {
    digitalPoles.push_back((4.0 + p) / (4.0 - p));
    denominator *= 4.0 - p;
  }
  gain *= (1.0 / denominator).real();
  const std::vector<Complex> zeros(static_cast<std::size_t>(n), Complex(-1.0, 0.0));
  const std::vector<Complex> bc = polyFromRoots(zeros);
  const std::vector<Complex> ac = polyFromRoots(digitalPoles);
  IirCoefficients f;
  for (const Complex& c : bc) f.b.push_back(gain * c.real());
  for (const Complex& c : ac) f.a.push_back(c.real());  // conjugate pairs: imaginary ~ 0
  return f;
}

FilterReport filtfilt(const IirCoefficients& filter, std::vector<double>& values) {
  checkFilter(filter);
  FilterReport report;
  filtfiltSeries(filter, lfilterZi(filter.b, filter.a), values.data(), values.size(), &report);
  return report;
}

FilterReport filtfilt(const IirCoefficients& filter, std::vector<Vec3>& values) {
  checkFilter(filter);
  const std::vector<double> zi = lfilterZi(filter.b, filter.a);
  FilterReport report;
  // Runs are the non-missing Vec3 samples: copy each axis, blanking partly missing samples,
  // so that x, y and z share the same runs.
  std::vector<double> axis(values.size());
  for (int a = 0; a < 3; ++a) {
    for (std::size_t i = 0; i < values.size(); ++i) {
      const Vec3& v = values[i];
      axis[i] = isMissing(v) ? kNaN : (a == 0 ? v.x : a == 1 ? v.y : v.z);
    }
    filtfiltSeries(filter, zi, axis.data(), axis.size(), a == 0 ? &report : nullptr);
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (isMissing(values[i])) continue;
      (a == 0 ? values[i].x : a == 1 ? values[i].y : values[i].z) = axis[i];
    }
  }
  return report;
}

FilterReport lowPassZeroPhase(std::vector<Vec3>& values, double sampleRate_Hz,
                              const ButterworthParams& params) {
  return filtfilt(designButterworthLowPass(params.order, params.cutoff_Hz, sampleRate_Hz), values);
}

}  // namespace armcap::algo
