// The per-movement outcome measures and the session summary (definitions and sources in
// metrics.h).
#include <armcap/algo/metrics.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace armcap::algo {
namespace {

// The noise floors (last column) are the mean |change| that every sensor effect of the
// simulated Kinect v1 (depth noise and quantisation, pixel noise, dropouts) made in each
// measure against the same motion rendered without them, over 21 movements of 2 trials
// (tests/metrics/noise_sensitivity.sh, its output in noise_sensitivity.txt). A real camera in
// a real room can only be noisier: they are lower bounds.
constexpr MeasureInfo kMeasures[kMeasureCount] = {
    {"movement_time", "s", "onset to offset of the hand movement", 0.022},
    {"peak_speed", "m/s", "peak hand speed", 0.007},
    {"time_to_peak_speed", "%", "time from onset to the peak hand speed, of the movement time",
     4.5},
    {"movement_units", "count", "speed rises of at least 20 mm/s, peaks at least 150 ms apart",
     1.33},
    {"path_length_ratio", "ratio", "hand path length over the straight-line distance", 0.002},
    {"sparc", "dimensionless", "spectral arc length of the hand speed (closer to 0: smoother)",
     0.015},
    {"log_dimensionless_jerk", "dimensionless", "log dimensionless jerk of the hand speed", 1.55},
    {"shoulder_flexion_rom", "deg", "active range of shoulder flexion", 0.18},
    {"shoulder_abduction_rom", "deg", "active range of shoulder abduction", 0.50},
    {"shoulder_rotation_rom", "deg", "active range of shoulder rotation", 0.95},
    {"elbow_flexion_rom", "deg", "active range of elbow flexion", 0.29},
    {"shoulder_flexion_peak_velocity", "deg/s", "peak angular velocity of shoulder flexion", 0.67},
    {"shoulder_abduction_peak_velocity", "deg/s", "peak angular velocity of shoulder abduction",
     8.8},
    {"shoulder_rotation_peak_velocity", "deg/s", "peak angular velocity of shoulder rotation",
     12.5},
    {"elbow_flexion_peak_velocity", "deg/s", "peak angular velocity of elbow flexion", 2.2},
    {"shoulder_elbow_coordination", "r",
     "correlation of shoulder flexion with elbow extension over the movement", 0.035},
    {"shoulder_displacement", "mm",
     "largest distance of the shoulder marker from its position at onset (compensation)", 3.5},
};

double& at(MeasureValues& values, Measure m) { return values[static_cast<int>(m)]; }

double distance(const Vec3& a, const Vec3& b) {
  const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// [AM11]: "a movement unit was defined as the difference between a local minimum and the next
// maximum velocity value that exceeded the amplitude limit of 20 mm/s, and the time between
// two subsequent peaks had to be at least 150 ms".
int movementUnits(const std::vector<double>& v, double rate_Hz, double amplitude_mps,
                  double minInterval_s) {
  int units = 0;
  double lowest = v.empty() ? 0.0 : v.front();  // the local minimum before the next peak
  std::ptrdiff_t lastPeak = -1;
  for (std::size_t i = 0; i < v.size(); ++i) {
    lowest = std::min(lowest, v[i]);
    const bool risesBefore = i == 0 || v[i] > v[i - 1];
    const bool fallsAfter = i + 1 == v.size() || v[i] >= v[i + 1];
    if (!(risesBefore && fallsAfter) || v[i] - lowest < amplitude_mps) continue;
    if (lastPeak >= 0 && static_cast<double>(static_cast<std::ptrdiff_t>(i) - lastPeak) / rate_Hz <
                             minInterval_s)
      continue;
    ++units;
    lastPeak = static_cast<std::ptrdiff_t>(i);
    lowest = v[i];
  }
  return units;
}

double pearson(const std::vector<double>& a, const std::vector<double>& b) {
  const std::size_t n = a.size();
  if (n < 3) return kNaN;
  double ma = 0, mb = 0;
  for (std::size_t i = 0; i < n; ++i) {
    ma += a[i];
    mb += b[i];
  }
  ma /= n;
  mb /= n;
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  if (!(saa > 0) || !(sbb > 0)) return kNaN;  // a joint that did not move: no correlation
  return sab / std::sqrt(saa * sbb);
}

double median(std::vector<double> values) {
  if (values.empty()) return kNaN;
  const std::size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  if (values.size() % 2) return values[mid];
  const double upper = values[mid];
  return 0.5 * (upper + *std::max_element(values.begin(), values.begin() + mid));
}

// |dθj/dt| at sample i, rad/s: central differences, one-sided at the ends of the series and
// next to a missing angle; NaN when neither neighbour has an angle.
double angularSpeed(const std::vector<JointAngles>& theta, int j, std::size_t i, double rate) {
  if (!std::isfinite(theta[i][j])) return kNaN;
  const std::size_t a = i > 0 && std::isfinite(theta[i - 1][j]) ? i - 1 : i;
  const std::size_t b = i + 1 < theta.size() && std::isfinite(theta[i + 1][j]) ? i + 1 : i;
  if (a == b) return kNaN;
  return std::abs(theta[b][j] - theta[a][j]) * rate / static_cast<double>(b - a);
}

bool handReliable(const MotionSeries& s, std::size_t i) {
  return i < s.hand_m.size() && !isMissing(s.hand_m[i]) && (s.reliable.empty() || s.reliable[i]);
}

void validate(const MotionSeries& s) {
  if (!(s.rate_Hz > 0)) throw std::invalid_argument("metrics: the rate must be positive");
  const std::size_t n = s.hand_m.size();
  if (s.shoulder_m.size() != n || (!s.theta_rad.empty() && s.theta_rad.size() != n) ||
      (!s.reliable.empty() && s.reliable.size() != n))
    throw std::invalid_argument(
        "metrics: hand, shoulder, angles and reliability series differ in length (" +
        std::to_string(n) + ", " + std::to_string(s.shoulder_m.size()) + ", " +
        std::to_string(s.theta_rad.size()) + ", " + std::to_string(s.reliable.size()) + ")");
}

}  // namespace

const MeasureInfo& measureInfo(Measure measure) {
  const int i = static_cast<int>(measure);
  if (i < 0 || i >= kMeasureCount) throw std::invalid_argument("measureInfo: no such measure");
  return kMeasures[i];
}

std::optional<Measure> measureNamed(std::string_view name) {
  for (int k = 0; k < kMeasureCount; ++k)
    if (name == kMeasures[k].name) return static_cast<Measure>(k);
  return std::nullopt;
}

bool withinNoise(Measure measure, double value) {
  return std::isfinite(value) &&
         std::abs(value) < kNoiseFloorRatio * measureInfo(measure).noiseFloor;
}

const char* toString(MovementStatus status) {
  switch (status) {
    case MovementStatus::Measured:
      return "measured";
    case MovementStatus::UnreliableSamples:
      return "unreliable_samples";
    case MovementStatus::CutOff:
      return "cut_off";
  }
  return "unknown";
}

const char* toString(SessionMetricsStatus status) {
  switch (status) {
    case SessionMetricsStatus::Ok:
      return "ok";
    case SessionMetricsStatus::NoMovement:
      return "no_movement";
    case SessionMetricsStatus::NoReliableMovement:
      return "no_reliable_movement";
    case SessionMetricsStatus::NotEnoughData:
      return "not_enough_data";
  }
  return "unknown";
}

MeasureValues measureMovement(const MotionSeries& s, const MovementSpan& span,
                              const MetricsParams& params) {
  validate(s);
  const std::size_t n = s.hand_m.size();
  if (span.first > span.last || span.last >= n || span.peak < span.first || span.peak > span.last)
    throw std::invalid_argument("measureMovement: the span is outside the series");
  MeasureValues out;
  out.fill(kNaN);
  const double rate = s.rate_Hz;
  const std::vector<double> wholeSpeed = handSpeed(s.hand_m, rate);
  const std::vector<double> v(wholeSpeed.begin() + span.first, wholeSpeed.begin() + span.last + 1);
  const bool speedKnown = std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
  const double duration_s = static_cast<double>(span.last - span.first) / rate;

  at(out, Measure::MovementTime) = duration_s;
  if (speedKnown) {
    const std::size_t peak = static_cast<std::size_t>(std::max_element(v.begin(), v.end()) - v.begin());
    at(out, Measure::PeakSpeed) = v[peak];
    if (duration_s > 0) at(out, Measure::TimeToPeakSpeed) = 100.0 * (peak / rate) / duration_s;
    at(out, Measure::MovementUnits) =
        movementUnits(v, rate, params.unitAmplitude_mps, params.unitMinInterval_s);
    // Smoothness is a property of the whole speed profile [BA15]: cut at the onset fraction it
    // would start and end on a step (a minimum-jerk reach cut at 10% scores -1.52, not -1.40).
    // The profile is taken on out to the speed minima before onset and after offset, where
    // the hand is as still as it gets (the noise floor when at rest).
    std::size_t a = span.first, b = span.last;
    while (a > 0 && handReliable(s, a - 1) && std::isfinite(wholeSpeed[a - 1]) &&
           wholeSpeed[a - 1] < wholeSpeed[a])
      --a;
    while (b + 1 < n && handReliable(s, b + 1) && std::isfinite(wholeSpeed[b + 1]) &&
           wholeSpeed[b + 1] < wholeSpeed[b])
      ++b;
    const std::vector<double> profile(wholeSpeed.begin() + a, wholeSpeed.begin() + b + 1);
    at(out, Measure::Sparc) = sparc(profile, rate, params.sparc);
    at(out, Measure::LogDimensionlessJerk) = logDimensionlessJerk(profile, rate);
  }

  // Path length ratio: the hand's path over the straight line from onset to offset.
  double path = 0.0;
  bool pathKnown = true;
  for (std::size_t i = span.first; i < span.last; ++i) {
    if (isMissing(s.hand_m[i]) || isMissing(s.hand_m[i + 1])) pathKnown = false;
    else path += distance(s.hand_m[i], s.hand_m[i + 1]);
  }
  const double straight = pathKnown ? distance(s.hand_m[span.first], s.hand_m[span.last]) : kNaN;
  if (pathKnown && straight >= params.minStraightDistance_m)
    at(out, Measure::PathLengthRatio) = path / straight;

  // Joint measures: every sample of the span must have its four angles.
  bool anglesKnown = !s.theta_rad.empty();
  for (std::size_t i = span.first; anglesKnown && i <= span.last; ++i)
    for (double a : s.theta_rad[i]) anglesKnown = anglesKnown && std::isfinite(a);
  if (anglesKnown) {
    for (int j = 0; j < 4; ++j) {
      double lo = INFINITY, hi = -INFINITY, fastest = 0.0;
      for (std::size_t i = span.first; i <= span.last; ++i) {
        lo = std::min(lo, s.theta_rad[i][j]);
        hi = std::max(hi, s.theta_rad[i][j]);
        const double speed = angularSpeed(s.theta_rad, j, i, rate);
        if (speed > fastest) fastest = speed;
      }
      out[static_cast<int>(Measure::ShoulderFlexionRom) + j] = rad2deg(hi - lo);
      out[static_cast<int>(Measure::ShoulderFlexionPeakVelocity) + j] = rad2deg(fastest);
    }
    // [AM11] interjoint coordination: shoulder flexion against elbow extension (-θ4).
    std::vector<double> flexion, extension;
    for (std::size_t i = span.first; i <= span.last; ++i) {
      flexion.push_back(s.theta_rad[i][0]);
      extension.push_back(-s.theta_rad[i][3]);
    }
    at(out, Measure::ShoulderElbowCoordination) = pearson(flexion, extension);
  }

  // The shoulder marker's largest distance from where it was at onset, mm.
  bool shoulderKnown = true;
  double farthest = 0.0;
  for (std::size_t i = span.first; i <= span.last; ++i) {
    if (isMissing(s.shoulder_m[i]) || isMissing(s.shoulder_m[span.first])) shoulderKnown = false;
    else farthest = std::max(farthest, distance(s.shoulder_m[i], s.shoulder_m[span.first]));
  }
  if (shoulderKnown) at(out, Measure::ShoulderDisplacement) = 1e3 * farthest;
  return out;
}

std::array<JointRange, 4> jointRanges(const std::vector<JointAngles>& theta, double rate_Hz) {
  if (!(rate_Hz > 0)) throw std::invalid_argument("jointRanges: the rate must be positive");
  std::array<JointRange, 4> out{};
  for (int j = 0; j < 4; ++j) {
    JointRange& r = out[j];
    double lo = INFINITY, hi = -INFINITY, fastest = -1.0;
    for (std::size_t i = 0; i < theta.size(); ++i) {
      if (!std::isfinite(theta[i][j])) continue;
      ++r.samples;
      lo = std::min(lo, theta[i][j]);
      hi = std::max(hi, theta[i][j]);
      const double speed = angularSpeed(theta, j, i, rate_Hz);
      if (speed > fastest) fastest = speed;
    }
    if (r.samples == 0) continue;
    r.min_deg = rad2deg(lo);
    r.max_deg = rad2deg(hi);
    r.range_deg = rad2deg(hi - lo);
    if (fastest >= 0) r.peakVelocity_degps = rad2deg(fastest);
  }
  return out;
}

double smallestRealDifference(const std::vector<double>& values) {
  const std::size_t n = values.size();
  if (n < 2) return kNaN;
  double mean = 0.0;
  for (double v : values) mean += v;
  mean /= static_cast<double>(n);
  double squares = 0.0;
  for (double v : values) squares += (v - mean) * (v - mean);
  const double sd = std::sqrt(squares / static_cast<double>(n - 1));
  const double semOfMedian = 1.2533 * sd / std::sqrt(static_cast<double>(n));
  return 1.96 * std::sqrt(2.0) * semOfMedian;
}

SessionMetrics computeSessionMetrics(const MotionSeries& s, const MetricsParams& params,
                                     double minReliableFraction) {
  validate(s);
  SessionMetrics out;
  out.median.fill(kNaN);
  out.smallestRealDifference.fill(kNaN);
  const std::size_t n = s.hand_m.size();
  out.samples = n;
  out.joints = jointRanges(s.theta_rad, s.rate_Hz);
  std::size_t reliable = 0;
  for (std::size_t i = 0; i < n; ++i) reliable += handReliable(s, i);
  out.reliableFraction = n ? static_cast<double>(reliable) / n : 0.0;
  if (n == 0 || out.reliableFraction < minReliableFraction) {
    out.status = SessionMetricsStatus::NotEnoughData;
    return out;
  }

  const std::vector<double> speed = handSpeed(s.hand_m, s.rate_Hz);
  for (const MovementSpan& span : segmentMovements(speed, s.rate_Hz, params.segmentation)) {
    MovementMetrics m;
    m.span = span;
    m.start_s = s.start_s + span.first / s.rate_Hz;
    m.end_s = s.start_s + span.last / s.rate_Hz;
    m.values.fill(kNaN);
    for (std::size_t i = span.first; i <= span.last; ++i) m.unreliableSamples += !handReliable(s, i);
    // A movement cut short by a hand gap or the recording's edge overlaps what is unknown.
    const bool cutAtStart = span.first == 0 || !std::isfinite(speed[span.first - 1]);
    const bool cutAtEnd = span.last + 1 >= n || !std::isfinite(speed[span.last + 1]);
    if (m.unreliableSamples > 0) {
      m.status = MovementStatus::UnreliableSamples;
    } else if (cutAtStart || cutAtEnd) {
      m.status = MovementStatus::CutOff;
    } else {
      m.values = measureMovement(s, span, params);
      ++out.measuredMovements;
    }
    out.movements.push_back(m);
  }
  if (out.movements.empty()) out.status = SessionMetricsStatus::NoMovement;
  else if (out.measuredMovements == 0) out.status = SessionMetricsStatus::NoReliableMovement;
  else out.status = SessionMetricsStatus::Ok;

  for (int k = 0; k < kMeasureCount; ++k) {
    std::vector<double> defined;
    for (const MovementMetrics& m : out.movements)
      if (m.status == MovementStatus::Measured && std::isfinite(m.values[k])) defined.push_back(m.values[k]);
    out.definedCount[k] = defined.size();
    out.median[k] = median(defined);
    out.smallestRealDifference[k] = smallestRealDifference(defined);
  }
  return out;
}

}  // namespace armcap::algo
