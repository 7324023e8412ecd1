// Fuzz target: OpenSim TRC reader (readTrc), then write and read back what it accepted.
//
// Contract (formats.h): any input parses or throws FormatError; a table that was read
// writes as TRC and reads back with the same markers and frame count.
#include <armcap/daemon/formats.h>

#include <sstream>

#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace armcap::daemon;
  MarkerTable table;
  try {
    std::istringstream in(armcap::fuzz::asText(data, size));
    table = readTrc(in, "fuzz.trc");
  } catch (const FormatError&) {
    return 0;
  }
  // Every frame holds one position per marker: the invariant writers and the pipeline use.
  if (table.positions_m.size() != table.names.size())
    armcap::fuzz::propertyFailed("readTrc: positions_m.size() != names.size()");
  for (const auto& marker : table.positions_m)
    if (marker.size() != table.frameCount())
      armcap::fuzz::propertyFailed("readTrc: a marker's frame count differs from time_s");
  std::ostringstream out;
  // Sizes are checked above; a name writeTrc cannot write (tab, line break) is the only
  // std::invalid_argument allowed.
  bool writableNames = true;
  for (const auto& name : table.names)
    writableNames = writableNames && !name.empty() && name.find_first_of("\t\r\n") == name.npos;
  try {
    writeTrc(out, table, "fuzz.trc");
  } catch (const std::invalid_argument& e) {
    if (writableNames) armcap::fuzz::propertyFailed(std::string("writeTrc refused: ") + e.what());
    return 0;
  }
  if (!writableNames)
    armcap::fuzz::propertyFailed("writeTrc wrote a name with a tab or line break");
  try {
    std::istringstream again(out.str());
    const MarkerTable back = readTrc(again, "fuzz.trc");
    if (back.frameCount() != table.frameCount() || back.names.size() != table.names.size())
      armcap::fuzz::propertyFailed("TRC round trip changed the frame or marker count");
  } catch (const FormatError& e) {
    armcap::fuzz::propertyFailed(std::string("writeTrc wrote a file readTrc rejects: ") + e.what());
  }
  return 0;
}
