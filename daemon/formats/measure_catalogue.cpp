// measureCatalogueJson: the outcome measures' names, units, meanings and noise floors, once
// for metrics.json (daemon_pipeline) and the API (daemon_api).
#include <armcap/daemon/formats.h>

#include <armcap/algo/metrics.h>

#include <nlohmann/json.hpp>

namespace armcap::daemon {

std::string measureCatalogueJson() {
  nlohmann::json catalogue = nlohmann::json::object();
  for (int k = 0; k < algo::kMeasureCount; ++k) {
    const algo::MeasureInfo& info = algo::measureInfo(static_cast<algo::Measure>(k));
    catalogue[info.name] = {
        {"unit", info.unit}, {"description", info.description}, {"noise_floor", info.noiseFloor}};
  }
  return catalogue.dump();
}

}  // namespace armcap::daemon
