// Fuzz target: the configuration file's reader (parseSettings), and --check-config's output.
//
// Contract (settings.h): any text parses or throws ConfigError. What --check-config prints
// (formatSettings: every key, effective values) is itself a valid configuration that parses
// to the same settings, and applying it live to the defaults works.
#include <armcap/daemon/settings.h>

#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace armcap::daemon;
  Settings settings;
  try {
    settings = parseSettings(armcap::fuzz::asText(data, size), "fuzz.toml");
  } catch (const ConfigError&) {
    return 0;
  }
  const std::string shown = formatSettings(settings);
  Settings again;
  try {
    again = parseSettings(shown, "check-config.toml");
  } catch (const ConfigError& e) {
    armcap::fuzz::propertyFailed(std::string("formatSettings output does not parse: ") +
                                 e.what() + "\n" + shown);
  }
  if (formatSettings(again) != shown)
    armcap::fuzz::propertyFailed("formatSettings -> parseSettings -> formatSettings changed:\n" +
                                 shown);
  Settings running;
  (void)applyLiveSettings(running, settings);
  return 0;
}
