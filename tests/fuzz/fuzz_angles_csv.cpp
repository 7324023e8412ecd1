// Fuzz target: angles.csv reader (readAnglesCsv), then write and read back what it accepted.
//
// Contract (formats.h): any input parses or throws FormatError; an AngleTable that was
// read writes as angles.csv and reads back with the same number of rows.
#include <armcap/daemon/formats.h>

#include <sstream>

#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace armcap::daemon;
  AngleTable table;
  try {
    std::istringstream in(armcap::fuzz::asText(data, size));
    table = readAnglesCsv(in, "fuzz.csv");
  } catch (const FormatError&) {
    return 0;
  }
  if (table.angles_deg.size() != table.time_s.size())
    armcap::fuzz::propertyFailed("readAnglesCsv: angles_deg.size() != time_s.size()");
  std::ostringstream out;
  writeAnglesCsv(out, table);
  try {
    std::istringstream again(out.str());
    if (readAnglesCsv(again, "fuzz.csv").time_s.size() != table.time_s.size())
      armcap::fuzz::propertyFailed("angles.csv round trip changed the row count");
  } catch (const FormatError& e) {
    armcap::fuzz::propertyFailed(
        std::string("writeAnglesCsv wrote a file readAnglesCsv rejects: ") + e.what());
  }
  return 0;
}
