// Fuzz target: Vicon Nexus CSV reader (readViconCsv).
//
// Contract (formats.h): any input parses or throws FormatError, and a table read has one
// position per marker and frame.
#include <armcap/daemon/formats.h>

#include <sstream>

#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace armcap::daemon;
  try {
    std::istringstream in(armcap::fuzz::asText(data, size));
    const MarkerTable table = readViconCsv(in, "fuzz.csv");
    if (table.positions_m.size() != table.names.size())
      armcap::fuzz::propertyFailed("readViconCsv: positions_m.size() != names.size()");
    for (const auto& marker : table.positions_m)
      if (marker.size() != table.frameCount())
        armcap::fuzz::propertyFailed("readViconCsv: a marker's frame count differs from time_s");
    for (const auto& name : table.names) (void)table.indexOf(name);
  } catch (const FormatError&) {
  }
  return 0;
}
