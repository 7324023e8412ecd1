// Kinematic outcome measures of upper-limb movement after stroke: a session cut into
// movements from the hand marker's speed, and per movement the measures the literature
// agrees on. Pure functions over sampled trajectories, no I/O.
//
// Sources of the definitions (each measure's comment says which it follows):
//  [AM11] Alt Murphy M, Willén C, Sunnerhagen KS. Kinematic variables quantifying upper-
//         extremity performance after stroke during reaching and drinking from a glass.
//         Neurorehabil Neural Repair 25(1):71-80, 2011.
//  [SC19] Schwarz A, Kanzler CM, Lambercy O, Luft AR, Veerbeek JM. Systematic review on
//         kinematic assessments of upper limb movements after stroke. Stroke 50(3):718-727,
//         2019 (the recommended set: movement time, smoothness, peak velocity, joint angles,
//         trunk displacement).
//  [BA15] Balasubramanian S, Melendez-Calderon A, Roby-Brami A, Burdet E. On the analysis
//         of movement smoothness. J NeuroEng Rehabil 12:112, 2015 (SPARC, LDLJ; reference
//         code github.com/siva82kb/SPARC, scripts/smoothness.py).
#pragma once

#include <armcap/algo/types.h>

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace armcap::algo {

// ---------------------------------------------------------------------------------------
// Smoothness of one speed profile [BA15]
// ---------------------------------------------------------------------------------------

/// SPARC settings: the published values of [BA15] (and its reference code's defaults).
struct SparcParams {
  double maxCutoff_Hz = 10.0;      ///< fc: the spectrum is never taken beyond this, Hz
  double amplitudeThreshold = 0.05;  ///< the arc ends where |V(f)|/|V(0)| last is >= this
  int padLevel = 4;                ///< zero padding: nfft = 2^(ceil(log2 N) + padLevel)
};

/// Spectral arc length of a speed profile sampled at sampleRate_Hz (dimensionless, <= 0;
/// -1.41 for a Gaussian or minimum-jerk bump, more negative when less smooth). NaN for
/// fewer than 2 samples, a non-finite sample or a profile that is zero throughout.
/// Throws std::invalid_argument for sampleRate_Hz <= 0 or bad parameters.
double sparc(const std::vector<double>& speed, double sampleRate_Hz, const SparcParams& params = {});

/// Log dimensionless jerk of a speed profile [BA15 eq. 5, reference code]:
/// -ln( (N dt)^3 / max|v|^2 * sum((d^2 v / dt^2)^2) dt ), second differences of v.
/// About -5.8 for a smooth bump at 100 Hz; more negative when less smooth. NaN for fewer than
/// 3 samples, a non-finite sample or zero speed throughout.
double logDimensionlessJerk(const std::vector<double>& speed, double sampleRate_Hz);

// ---------------------------------------------------------------------------------------
// Input: one session's filtered trajectories on a uniform grid
// ---------------------------------------------------------------------------------------

/// One session, every series on the grid time(i) = start_s + i / rate_Hz.
struct MotionSeries {
  double rate_Hz = 30.0;
  double start_s = 0.0;
  /// Hand and shoulder markers in one trunk-fixed set of axes (the body frame B of
  /// algo/kinematics.md, origin anywhere fixed), metres, filtered; NaN = missing.
  std::vector<Vec3> hand_m;
  std::vector<Vec3> shoulder_m;
  /// Joint angles θ1..θ4 (algo/kinematics.md), radians; NaN where not estimated. Empty: no
  /// angles (the joint measures are then NaN).
  std::vector<JointAngles> theta_rad;
  /// false where a sample must not be measured (a marker bridged or hidden, angles not
  /// solved from the markers). Empty: every sample with a hand is reliable.
  std::vector<bool> reliable;
};

// ---------------------------------------------------------------------------------------
// Segmentation into movements
// ---------------------------------------------------------------------------------------

/// How a session is cut into movements from the hand marker's speed.
struct SegmentationParams {
  /// A movement starts and ends where the hand speed crosses this fraction of the
  /// movement's peak speed. [AM11] used 2% with a 240 Hz optical system; 10% keeps the
  /// onset out of the noise floor of a 30 Hz depth camera (about 1-2 cm/s after filtering),
  /// at the cost of starting ~9% of a minimum-jerk movement's duration after it begins.
  double onsetFraction = 0.10;
  /// Slower than this the hand is at rest: a movement must peak above it, m/s.
  double minPeakSpeed_mps = 0.10;
  /// Movements shorter than this (onset to offset) are dropped as twitches, seconds.
  double minDuration_s = 0.25;
  /// Two movements whose below-threshold gap is shorter than this are one (a dip of a
  /// jerky movement, a reversal without a pause such as the screwing task's), seconds.
  /// The screwing task's turns dip below the onset fraction for ~0.1-0.25 s; a pause at a
  /// target of the paper's protocol keeps the hand below it for 0.5 s or more.
  double minSeparation_s = 0.35;
  /// A movement the hand marker disappears in (both sides cut by missing samples, not by
  /// the onset fraction) is one movement seen through a gap when the gap is shorter than
  /// this, seconds: it is found, and not measured.
  double maxHiddenGap_s = 1.0;
};

/// One movement: samples [first, last] of the series (inclusive).
struct MovementSpan {
  std::size_t first = 0;
  std::size_t last = 0;
  std::size_t peak = 0;  ///< sample of the peak hand speed
};

/// Hand speed |dp/dt| by central differences, m/s; NaN where a neighbour is missing (and
/// at both ends). Throws std::invalid_argument for rate_Hz <= 0.
std::vector<double> handSpeed(const std::vector<Vec3>& hand_m, double rate_Hz);

/// The movements of a speed profile in time order, none overlapping. A movement grows from
/// each run above minPeakSpeed_mps out to the onsetFraction crossings of its own peak (never
/// across a missing speed sample), runs closer than minSeparation_s are merged (and those
/// parted only by a hand gap shorter than maxHiddenGap_s: the span then holds the missing
/// samples), and those shorter than minDuration_s are dropped.
std::vector<MovementSpan> segmentMovements(const std::vector<double>& speed_mps, double rate_Hz,
                                           const SegmentationParams& params = {});

// ---------------------------------------------------------------------------------------
// Measures
// ---------------------------------------------------------------------------------------

/// Every per-movement measure, in the order of measureInfo().
enum class Measure : int {
  MovementTime,           ///< s, onset to offset [AM11]
  PeakSpeed,              ///< m/s, peak hand speed [AM11, SC19]
  TimeToPeakSpeed,        ///< % of the movement time at which the peak occurs [AM11]
  MovementUnits,          ///< count [AM11]: rises of >= unitAmplitude, peaks >= 150 ms apart
  PathLengthRatio,        ///< hand path length / straight-line distance, >= 1
  Sparc,                  ///< spectral arc length of the speed profile [BA15]
  LogDimensionlessJerk,   ///< LDLJ of the speed profile [BA15]
  ShoulderFlexionRom,     ///< deg, active range of motion (max - min) in the movement
  ShoulderAbductionRom,   ///< deg
  ShoulderRotationRom,    ///< deg
  ElbowFlexionRom,        ///< deg
  ShoulderFlexionPeakVelocity,   ///< deg/s, peak |dθ/dt|
  ShoulderAbductionPeakVelocity, ///< deg/s
  ShoulderRotationPeakVelocity,  ///< deg/s
  ElbowFlexionPeakVelocity,      ///< deg/s
  ShoulderElbowCoordination,     ///< Pearson r of shoulder flexion with elbow extension [AM11]
  ShoulderDisplacement,   ///< mm, largest distance of the shoulder marker from its position
                          ///< at onset: the compensation three markers can show (the
                          ///< trunk itself is not measured) [AM11 "trunk displacement"]
};
inline constexpr int kMeasureCount = 17;

/// Name (snake_case, as in metrics.json and the database), unit, one line of meaning, and
/// how much the system's own noise moves it.
struct MeasureInfo {
  const char* name;
  const char* unit;
  const char* description;
  /// Mean |change| that the depth camera's sensor effects make in the measure of a movement,
  /// in its unit: measured on the simulated Kinect v1 against the same motion without them
  /// (tests/metrics/noise_sensitivity.sh), so a lower bound for a real camera.
  double noiseFloor;
};
const MeasureInfo& measureInfo(Measure measure);

/// The measure whose MeasureInfo::name is `name`, if any.
std::optional<Measure> measureNamed(std::string_view name);

/// A value is within the system's noise when the noise floor is more than a fifth of it.
inline constexpr double kNoiseFloorRatio = 5.0;

/// true when |value| < kNoiseFloorRatio * the measure's noise floor: the number says more
/// about the camera than about the movement (movement units and LDLJ on every smooth
/// movement, a shoulder displacement of a few millimetres, the peak velocity of a joint that
/// hardly moved). false for NaN.
bool withinNoise(Measure measure, double value);

/// Measures of one movement; NaN where a measure is not defined (see the status notes).
using MeasureValues = std::array<double, kMeasureCount>;

/// Measurement settings.
struct MetricsParams {
  SegmentationParams segmentation;
  SparcParams sparc;
  /// A movement unit is a rise from a local speed minimum to the next maximum of at least
  /// this much [AM11: 20 mm/s], m/s ...
  double unitAmplitude_mps = 0.020;
  /// ... with at least this much time between two counted peaks [AM11: 150 ms], seconds.
  double unitMinInterval_s = 0.150;
  /// Path length ratio is not defined when the hand ends closer than this to where it
  /// started (a reach out and back, the screwing task): the ratio would be noise, metres.
  double minStraightDistance_m = 0.05;
};

enum class MovementStatus {
  Measured,           ///< every sample of the movement was reliable
  UnreliableSamples,  ///< it overlaps unreliable samples: no measure is given
  CutOff,             ///< the recording's edge or a hidden hand cuts it: no measure is given
};
const char* toString(MovementStatus status);

struct MovementMetrics {
  MovementSpan span;
  double start_s = 0.0;  ///< time of span.first
  double end_s = 0.0;    ///< time of span.last
  MovementStatus status = MovementStatus::Measured;
  std::size_t unreliableSamples = 0;  ///< samples of the span that were not reliable
  MeasureValues values{};             ///< all NaN unless Measured
};

enum class SessionMetricsStatus {
  Ok,                 ///< at least one movement measured
  NoMovement,         ///< the hand never moved faster than minPeakSpeed_mps
  NoReliableMovement, ///< movements were found but each overlaps unreliable samples
  NotEnoughData,      ///< fewer than minReliableFraction of the samples have a reliable hand
};
const char* toString(SessionMetricsStatus status);

/// One joint over a whole session: range of motion and peak angular velocity.
struct JointRange {
  std::size_t samples = 0;  ///< samples with an angle; 0: every value NaN
  double min_deg = kNaN;
  double max_deg = kNaN;
  double range_deg = kNaN;  ///< max - min
  /// Peak |dθ/dt| by central differences (one-sided at the ends and next to a missing
  /// angle), deg/s; NaN without two neighbouring angles.
  double peakVelocity_degps = kNaN;
};

/// Per joint θ1..θ4, the range and peak velocity over every sample that has an angle.
/// Throws std::invalid_argument for rate_Hz <= 0.
std::array<JointRange, 4> jointRanges(const std::vector<JointAngles>& theta_rad, double rate_Hz);

/// A session's movements and their summary.
struct SessionMetrics {
  /// Whole-session range and peak velocity per joint (whatever the status).
  std::array<JointRange, 4> joints{};
  SessionMetricsStatus status = SessionMetricsStatus::NoMovement;
  std::size_t samples = 0;
  double reliableFraction = 0.0;  ///< samples with a reliable hand, of all samples
  std::vector<MovementMetrics> movements;
  std::size_t measuredMovements = 0;
  /// Per measure, the median over measured movements where it is defined; NaN when none.
  MeasureValues median{};
  /// Per measure, how many measured movements define it.
  std::array<std::size_t, kMeasureCount> definedCount{};
  /// Per measure, the smallest real difference of the median (smallestRealDifference());
  /// NaN with fewer than 2 defining movements.
  MeasureValues smallestRealDifference{};
};

/// The smallest difference between two sessions' medians of a measure that is more than
/// this session's own movement-to-movement spread, at 95%: SRD = 1.96 sqrt(2) SEM, the SEM
/// of the median of n values taken as 1.2533 s / sqrt(n) (s: their sample standard
/// deviation). The form of the SRD is the test-retest one of Alt Murphy et al. 2012
/// (Beckerman et al. 2001); the SEM here is within-session, so it sees the patient's
/// variability and the system's noise, not day-to-day changes. NaN for n < 2.
double smallestRealDifference(const std::vector<double>& values);

/// Measures of one movement of `series` (the span's samples only). Throws
/// std::invalid_argument when the span is outside the series.
MeasureValues measureMovement(const MotionSeries& series, const MovementSpan& span,
                              const MetricsParams& params = {});

/// Segments the session and measures each movement. A session where fewer than
/// minReliableFraction of the samples have a reliable hand gets NotEnoughData and no
/// movements: a few glimpses of the hand are no session. Throws std::invalid_argument for
/// series of different lengths or rate_Hz <= 0.
SessionMetrics computeSessionMetrics(const MotionSeries& series, const MetricsParams& params = {},
                                     double minReliableFraction = 0.5);

}  // namespace armcap::algo
