// Robustness: thousands of deterministic mutations of valid files (deleted, inserted and
// replaced characters, truncation) must either parse or throw FormatError, never crash or
// throw anything else. Run under ARMCAP_SANITIZE=ON to catch memory errors too.
#include <armcap/daemon/formats.h>

#include <gtest/gtest.h>

#include <functional>
#include <random>
#include <sstream>
#include <string>

namespace {

using armcap::daemon::FormatError;

using Reader = std::function<void(std::istream&)>;

const char* kTrc =
    "PathFileType\t4\t(X/Y/Z)\tm.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
    "OrigNumFrames\n30.00\t30.00\t3\t2\tmm\t30.00\t1\t3\n"
    "Frame#\tTime\ta\t\t\tb\t\t\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n"
    "1\t0.000\t1.5\t-2\t3e2\t4\t5\t6\n2\t0.033\t\t\t\t4\t5\t6\n3\t0.067\t1\t2\t3\t4\t5\t6\n";
const char* kVicon =
    "Trajectories\r\n100\r\n,,S:a,,,S:b,,\r\nFrame,Sub Frame,X,Y,Z,X,Y,Z\r\n"
    ",,mm,mm,mm,mm,mm,mm\r\n1,0,1,2,3,4,5,6\r\n2,0,,,,4,5,6\r\n\r\n";
const char* kAngles =
    "time_s,shoulder_flexion_deg,shoulder_abduction_deg,shoulder_rotation_deg,"
    "elbow_flexion_deg\n0.0,1,2,3,4\n0.033,,,,\n0.067,-1.5,2e1,+3,4\n";
const char* kMot =
    "angles\nversion=1\nnRows=2\nnColumns=5\ninDegrees=yes\nendheader\n"
    "time\tarm_flex_r\tarm_add_r\tarm_rot_r\telbow_flex_r\n0\t1\t2\t3\t4\n0.1\t1\t2\t3\t4\n";

/// Returns how many mutants parsed; fails the test on any exception but FormatError.
int mutate(const std::string& original, const Reader& read, unsigned seed) {
  std::mt19937 random(seed);
  const std::string alphabet = "\t\n\r,.-+e0123456789 =abcXnNaif:";
  int parsed = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string text = original;
    const int edits = 1 + static_cast<int>(random() % 4);
    for (int e = 0; e < edits && !text.empty(); ++e) {
      const std::size_t at = random() % text.size();
      const char c = alphabet[random() % alphabet.size()];
      switch (random() % 4) {
        case 0:
          text.erase(at, 1);
          break;
        case 1:
          text.insert(at, 1, c);
          break;
        case 2:
          text[at] = c;
          break;
        default:
          text.resize(at);
          break;
      }
    }
    std::istringstream in(text);
    try {
      read(in);
      ++parsed;
    } catch (const FormatError& error) {
      EXPECT_NE(std::string(error.what()).find("mutant"), std::string::npos);
    } catch (const std::exception& other) {
      ADD_FAILURE() << "not a FormatError: " << other.what() << "\n--- input ---\n" << text;
      return parsed;
    }
  }
  return parsed;
}

TEST(FormatRobustness, MutatedTrcParsesOrGivesFormatError) {
  const int parsed = mutate(
      kTrc, [](std::istream& in) { armcap::daemon::readTrc(in, "mutant"); }, 1);
  EXPECT_GT(parsed, 0);  // some mutants are still valid files
}

TEST(FormatRobustness, MutatedViconCsvParsesOrGivesFormatError) {
  mutate(
      kVicon, [](std::istream& in) { armcap::daemon::readViconCsv(in, "mutant"); }, 2);
}

TEST(FormatRobustness, MutatedAnglesCsvParsesOrGivesFormatError) {
  mutate(
      kAngles, [](std::istream& in) { armcap::daemon::readAnglesCsv(in, "mutant"); }, 3);
}

TEST(FormatRobustness, MutatedMotParsesOrGivesFormatError) {
  mutate(
      kMot,
      [](std::istream& in) {
        armcap::daemon::anglesFromMot(armcap::daemon::readMot(in, "mutant"), "mutant");
      },
      4);
}

}  // namespace
