// Fuzz target: OpenSim .mot/.sto reader (readMot) and the angle mapping (anglesFromMot).
//
// Contract (formats.h): any input parses or throws FormatError; every column of a table
// read has rowCount() values; anglesFromMot either maps or throws FormatError.
#include <armcap/daemon/formats.h>

#include <sstream>

#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace armcap::daemon;
  MotTable mot;
  try {
    std::istringstream in(armcap::fuzz::asText(data, size));
    mot = readMot(in, "fuzz.mot");
  } catch (const FormatError&) {
    return 0;
  }
  if (mot.data.size() != mot.columns.size())
    armcap::fuzz::propertyFailed("readMot: data.size() != columns.size()");
  for (const auto& column : mot.data)
    if (column.size() != mot.rowCount())
      armcap::fuzz::propertyFailed("readMot: columns of different lengths");
  try {
    const AngleTable angles = anglesFromMot(mot, "fuzz.mot");
    if (angles.angles_deg.size() != angles.time_s.size())
      armcap::fuzz::propertyFailed("anglesFromMot: angles_deg.size() != time_s.size()");
  } catch (const FormatError&) {
  }
  return 0;
}
