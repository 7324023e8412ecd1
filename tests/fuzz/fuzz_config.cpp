// Fuzz target: armcapd's configuration parser (parseConfig), and --check-config's output.
//
// Contract (config.h): any text parses or throws ConfigError. What --check-config prints
// (formatConfig: every key, effective values) is itself a valid configuration that parses
// to the same settings, and applying it live to the defaults works.
#include <armcap/daemon/config.h>

#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace armcap::daemon;
  DaemonConfig config;
  try {
    config = parseConfig(armcap::fuzz::asText(data, size), "fuzz.toml");
  } catch (const ConfigError&) {
    return 0;
  }
  const std::string shown = formatConfig(config);
  DaemonConfig again;
  try {
    again = parseConfig(shown, "check-config.toml");
  } catch (const ConfigError& e) {
    armcap::fuzz::propertyFailed(std::string("formatConfig output does not parse: ") + e.what() +
                                 "\n" + shown);
  }
  if (formatConfig(again) != shown)
    armcap::fuzz::propertyFailed("formatConfig -> parseConfig -> formatConfig changed:\n" + shown);
  DaemonConfig running;
  (void)applyLiveKeys(running, config);
  return 0;
}
