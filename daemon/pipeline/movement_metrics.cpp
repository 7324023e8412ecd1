// The trajectory stage's result as the metrics library's input, and metrics.json
// (daemon/armcap/cli.md): one entry per movement, the session summary, each measure's unit.
#include "metrics_json.h"

#include <armcap/daemon/formats.h>
#include <armcap/daemon/trajectory_pipeline.h>
#include <armcap/daemon/version.h>

#include <cmath>
#include <string>

namespace armcap::daemon {
namespace {

using nlohmann::json;

// JSON has no NaN: a number that does not exist is null.
json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json measuresJson(const algo::MeasureValues& values) {
  json out = json::object();
  for (int k = 0; k < algo::kMeasureCount; ++k)
    out[algo::measureInfo(static_cast<algo::Measure>(k)).name] = number(values[k]);
  return out;
}

// Why a session has no numbers, in words a clinician reads.
std::string statusMessage(const algo::SessionMetrics& m, const algo::MetricsParams& params,
                          double minReliableFraction) {
  char buf[200];
  switch (m.status) {
    case algo::SessionMetricsStatus::Ok:
      return "";
    case algo::SessionMetricsStatus::NoMovement:
      std::snprintf(buf, sizeof buf, "not enough data: the hand never moved faster than %.2f m/s",
                    params.segmentation.minPeakSpeed_mps);
      return buf;
    case algo::SessionMetricsStatus::NoReliableMovement:
      return "not enough data: every movement overlaps samples where a marker was hidden or "
             "the angles were not solved from the markers";
    case algo::SessionMetricsStatus::NotEnoughData:
      std::snprintf(buf, sizeof buf,
                    "not enough data: the hand was tracked in %.0f%% of the samples, at least "
                    "%.0f%% needed",
                    100.0 * m.reliableFraction, 100.0 * minReliableFraction);
      return buf;
  }
  return "";
}

}  // namespace

json metricsSummaryJson(const algo::SessionMetrics& m, const algo::MetricsParams& params) {
  json defined = json::object(), withinNoise = json::object();
  for (int k = 0; k < algo::kMeasureCount; ++k) {
    const auto measure = static_cast<algo::Measure>(k);
    defined[algo::measureInfo(measure).name] = m.definedCount[k];
    withinNoise[algo::measureInfo(measure).name] = algo::withinNoise(measure, m.median[k]);
  }
  json out = {{"status", algo::toString(m.status)},
              {"samples", m.samples},
              {"reliable_fraction", m.reliableFraction},
              {"movements", m.movements.size()},
              {"measured_movements", m.measuredMovements},
              {"median", measuresJson(m.median)},
              {"smallest_real_difference", measuresJson(m.smallestRealDifference)},
              {"within_noise", withinNoise},
              {"defined_movements", defined}};
  const std::string message = statusMessage(m, params, 0.5);
  if (!message.empty()) out["message"] = message;
  return out;
}

json jointRangesJson(const algo::SessionMetrics& m) {
  json out = json::object();
  for (int j = 0; j < 4; ++j) {
    const algo::JointRange& r = m.joints[j];
    out[algo::kJointNames[j]] = {{"min_deg", number(r.min_deg)},
                           {"max_deg", number(r.max_deg)},
                           {"range_deg", number(r.range_deg)},
                           {"peak_velocity_deg_s", number(r.peakVelocity_degps)}};
  }
  return out;
}

algo::MotionSeries movementSeries(const TrajectoryResult& r) {
  algo::MotionSeries s;
  s.rate_Hz = r.grid.rate_Hz;
  s.start_s = r.grid.start_s;
  s.hand_m = r.hand_m;
  s.shoulder_m = r.shoulder_m;
  const std::size_t n = r.hand_m.size();
  s.theta_rad.assign(n, {algo::kNaN, algo::kNaN, algo::kNaN, algo::kNaN});
  s.reliable.assign(n, false);
  constexpr std::uint16_t kNotFromMarkers = algo::kElbowMissing | algo::kHandMissing |
                                            algo::kShoulderBridged | algo::kNotEstimated;
  for (std::size_t i = 0; i < n; ++i) {
    const bool markersKnown = !algo::isMissing(r.hand_m[i]) && !algo::isMissing(r.elbow_m[i]) &&
                              !algo::isMissing(r.shoulder_m[i]);
    const bool solved = i < r.ik.samples.size() && !(r.ik.samples[i].flags & kNotFromMarkers);
    if (i < r.ik.samples.size()) s.theta_rad[i] = r.ik.samples[i].theta_rad;
    s.reliable[i] = markersKnown && solved;
  }
  return s;
}

std::string metricsJson(const TrajectoryResult& r) {
  const algo::MetricsParams& p = r.settings.metrics;
  const algo::SessionMetrics& m = r.metrics;
  const json units = json::parse(measureCatalogueJson());
  json movements = json::array();
  for (std::size_t i = 0; i < m.movements.size(); ++i) {
    const algo::MovementMetrics& mv = m.movements[i];
    json entry = {{"index", i + 1},
                  {"start_s", mv.start_s},
                  {"end_s", mv.end_s},
                  {"peak_s", r.grid.time_s(mv.span.peak)},
                  {"status", algo::toString(mv.status)},
                  {"unreliable_samples", mv.unreliableSamples}};
    if (mv.status == algo::MovementStatus::Measured) {
      entry["measures"] = measuresJson(mv.values);
    } else {
      entry["measures"] = nullptr;
      entry["message"] =
          mv.status == algo::MovementStatus::CutOff
              ? "not measured: the recording, or a time the hand was hidden, cuts the movement "
                "short"
              : "not measured: the movement overlaps samples where a marker was hidden or the "
                "angles were not solved from the markers";
    }
    movements.push_back(entry);
  }
  const algo::SegmentationParams& seg = p.segmentation;
  json doc = {
      {"armcap_version", kVersion},
      {"summary", metricsSummaryJson(m, p)},
      {"joints", jointRangesJson(m)},
      {"movements", movements},
      {"measures", units},
      {"settings",
       {{"segmentation",
         {{"onset_fraction_of_peak", seg.onsetFraction},
          {"min_peak_speed_mps", seg.minPeakSpeed_mps},
          {"min_duration_s", seg.minDuration_s},
          {"min_separation_s", seg.minSeparation_s}}},
        {"movement_units",
         {{"amplitude_mps", p.unitAmplitude_mps}, {"min_interval_s", p.unitMinInterval_s}}},
        {"sparc",
         {{"max_cutoff_Hz", p.sparc.maxCutoff_Hz},
          {"amplitude_threshold", p.sparc.amplitudeThreshold},
          {"pad_level", p.sparc.padLevel}}},
        {"path_length_ratio_min_distance_m", p.minStraightDistance_m}}},
  };
  return doc.dump(2) + "\n";
}

}  // namespace armcap::daemon
