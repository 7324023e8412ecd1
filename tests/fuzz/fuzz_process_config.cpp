// Fuzz target: the pipeline TOML of `armcap process --config` (loadProcessConfig).
//
// Contract (settings.h): any file loads or throws ProcessError naming the setting.
// loadProcessConfig reads a path, so each input is written to one scratch file first.
#include <armcap/daemon/settings.h>

#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace armcap::daemon;
  const std::filesystem::path file = armcap::fuzz::scratchDirectory() / "process.toml";
  armcap::fuzz::writeFile(file, armcap::fuzz::asText(data, size));
  ProcessSettings settings;
  try {
    loadProcessConfig(file.string(), settings);
  } catch (const ProcessError&) {
  }
  return 0;
}
