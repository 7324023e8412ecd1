// The paper II.B marker chain in order: resample to 30 Hz, fill short gaps, low-pass.
#include <armcap/algo/signal.h>

#include <algorithm>
#include <stdexcept>
#include <string>

namespace armcap::algo {

ResampleParams boundedByGapFill(const ResampleParams& resample, const GapFillParams& gapFill) {
  // Nothing is invented across a gap longer than the gap-fill limit, by either stage.
  ResampleParams bounded = resample;
  bounded.maxInterval_periods =
      std::min(resample.maxInterval_periods, static_cast<double>(gapFill.maxGap_samples));
  return bounded;
}

ConditionedMarkers conditionMarkers(const std::vector<double>& times_s,
                                    const std::vector<std::vector<Vec3>>& markers,
                                    const SignalChainParams& params) {
  std::vector<bool> anyValid(times_s.size(), false);
  for (std::size_t m = 0; m < markers.size(); ++m) {
    if (markers[m].size() != times_s.size()) {
      throw std::invalid_argument("conditionMarkers: marker " + std::to_string(m) + " has " +
                                  std::to_string(markers[m].size()) + " samples for " +
                                  std::to_string(times_s.size()) + " times");
    }
    for (std::size_t i = 0; i < times_s.size(); ++i) {
      if (!isMissing(markers[m][i])) anyValid[i] = true;
    }
  }
  ConditionedMarkers out;
  // One grid for all markers (so that samples line up for the IK), aligned to the first
  // input time where any marker was seen: time_s stays in the recording's time base.
  out.grid = gridForValidSamples(times_s, anyValid, params.resample.rate_Hz);
  const std::vector<double> gridTimes = out.grid.times_s();
  IirCoefficients lowPass;
  if (params.filterEnabled && out.grid.count > 0) {
    lowPass =
        designButterworthLowPass(params.lowPass.order, params.lowPass.cutoff_Hz, out.grid.rate_Hz);
  }
  const ResampleParams resampleParams = boundedByGapFill(params.resample, params.gapFill);
  for (const std::vector<Vec3>& series : markers) {
    std::vector<Vec3> resampled = resample(times_s, series, out.grid, resampleParams);
    out.gapFill.push_back(fillGaps(gridTimes, resampled, params.gapFill));
    FilterReport filterReport;
    if (params.filterEnabled && out.grid.count > 0) filterReport = filtfilt(lowPass, resampled);
    out.filter.push_back(filterReport);
    out.markers.push_back(std::move(resampled));
  }
  return out;
}

}  // namespace armcap::algo
