// Helpers shared by the file-format tests (tests/formats and the fuzz regressions).
#pragma once

#include <armcap/daemon/formats.h>

#include <sstream>
#include <string>

namespace armcap::test {

#ifdef ARMCAP_TEST_DATA_DIR
/// The pyomeca upper-limb trial (Vicon CSV, TRC and OpenSim .mot of one recording).
inline const std::string kPyomecaDir = ARMCAP_TEST_DATA_DIR "/pyomeca-upperlimb-vicon";
#endif

/// Runs read(stream, "bad.file") on `text` and returns the FormatError message, "" when it
/// did not throw (any other exception propagates and fails the test).
template <typename Reader>
std::string formatErrorOf(Reader read, const std::string& text) {
  std::istringstream in(text);
  try {
    read(in, "bad.file");
  } catch (const daemon::FormatError& e) {
    return e.what();
  }
  return "";
}

}  // namespace armcap::test
