// `armcap simulate` end to end: the files it writes, same seed same bytes, one-line errors.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
const std::string kArmcap = std::string(ARMCAP_BINARY_DIR) + "/daemon/armcap/armcap";

struct CliRun {
  int exitCode;
  std::string stderrText;
};

CliRun run(const std::string& arguments) {
  const std::string errPath =
      (fs::temp_directory_path() / ("armcap_sim_err_" + std::to_string(getpid()))).string();
  const int status = std::system((kArmcap + " " + arguments + " >/dev/null 2>" + errPath).c_str());
  std::ifstream in(errPath);
  std::stringstream text;
  text << in.rdbuf();
  fs::remove(errPath);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, text.str()};
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<std::string> lines(const fs::path& p) {
  std::ifstream in(p);
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

class SimulateCli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kArmcap)) GTEST_SKIP() << "armcap is not built: " << kArmcap;
    root_ = fs::temp_directory_path() / ("armcap_simulate_" + std::to_string(getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }
  fs::path root_;
};

TEST_F(SimulateCli, WritesARecordingWithTruthAndRepeatsItByteForByte) {
  const std::string common = " --duration 1.5 --subject 2 --occlude elbow:0.5:1.0 --quiet";
  ASSERT_EQ(run("simulate --out " + (root_ / "a").string() + " --seed 4" + common).exitCode, 0);
  ASSERT_EQ(run("simulate --out " + (root_ / "b").string() + " --seed 4" + common).exitCode, 0);
  ASSERT_EQ(run("simulate --out " + (root_ / "c").string() + " --seed 5" + common).exitCode, 0);
  for (const char* file :
       {"camera.json", "subject.json", "rgb.txt", "depth.txt", "truth.csv", "truth_markers.csv"})
    ASSERT_TRUE(fs::exists(root_ / "a" / file)) << file;
  const std::vector<std::string> truth = lines(root_ / "a" / "truth.csv");
  EXPECT_EQ(truth.front(),
            "time_s,shoulder_flexion_deg,shoulder_abduction_deg,shoulder_rotation_deg,"
            "elbow_flexion_deg");
  const std::vector<std::string> markers = lines(root_ / "a" / "truth_markers.csv");
  EXPECT_EQ(markers.front().substr(0, 43), "time_s,shoulder_x_m,shoulder_y_m,shoulder_z");
  std::vector<std::string> rgb;
  for (const std::string& line : lines(root_ / "a" / "rgb.txt"))
    if (!line.empty() && line[0] != '#') rgb.push_back(line);
  // One truth row per frame, at the frame's own timestamp; 25-30 Hz for 1.5 s.
  EXPECT_EQ(truth.size() - 1, rgb.size());
  EXPECT_EQ(markers.size() - 1, rgb.size());
  EXPECT_GE(rgb.size(), 38u);
  EXPECT_LE(rgb.size(), 46u);
  EXPECT_EQ(truth[5].substr(0, truth[5].find(',')), rgb[4].substr(0, rgb[4].find(' ')));
  // Same seed: the same bytes, images included; another seed: other noise and timing.
  for (const char* file : {"rgb.txt", "depth.txt", "truth.csv", "truth_markers.csv"})
    EXPECT_EQ(slurp(root_ / "a" / file), slurp(root_ / "b" / file)) << file;
  const std::string image = rgb[20].substr(rgb[20].find(' ') + 1);
  EXPECT_EQ(slurp(root_ / "a" / image), slurp(root_ / "b" / image));
  EXPECT_NE(slurp(root_ / "a" / "rgb.txt"), slurp(root_ / "c" / "rgb.txt"));
}

TEST_F(SimulateCli, BadArgumentsGiveOneLineAndANonZeroExit) {
  for (const std::string args :
       {"simulate", "simulate --out X --subject 0", "simulate --out X --side middle",
        "simulate --out X --occlude knee:1:2", "simulate --out X --occlude elbow:3:2",
        "simulate --out X --tilt 40"}) {
    const CliRun r = run(args);
    EXPECT_NE(r.exitCode, 0) << args;
    EXPECT_EQ(std::count(r.stderrText.begin(), r.stderrText.end(), '\n'), 1)
        << args << ": " << r.stderrText;
  }
  // An existing recording is never overwritten.
  const std::string out = (root_ / "once").string();
  ASSERT_EQ(run("simulate --quiet --duration 0.2 --out " + out).exitCode, 0);
  const CliRun again = run("simulate --quiet --duration 0.2 --out " + out);
  EXPECT_EQ(again.exitCode, 1);
  EXPECT_EQ(std::count(again.stderrText.begin(), again.stderrText.end(), '\n'), 1);
}

}  // namespace
