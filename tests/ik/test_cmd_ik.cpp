// `armcap ik` end to end: a TRC file in, daemon/armcap/cli.md's files out; bad input, one line.
#include <armcap/daemon/formats.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

#include "ik_synthetic.h"

namespace armcap {
namespace {

namespace fs = std::filesystem;

const std::string kArmcap = std::string(ARMCAP_BINARY_DIR) + "/daemon/armcap/armcap";

struct CommandRun {
  int exitCode = -1;
  std::string stderrText;
};

CommandRun runArmcap(const std::string& args, const fs::path& dir) {
  const fs::path err = dir / "stderr.txt";
  const std::string command = kArmcap + " " + args + " >/dev/null 2>" + err.string();
  const int status = std::system(command.c_str());
  CommandRun r;
  r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(err);
  r.stderrText.assign(std::istreambuf_iterator<char>(in), {});
  return r;
}

class CmdIk : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("armcap_cmd_ik_" + std::to_string(getpid()));
    fs::create_directories(dir_);
    // A 60 Hz lab file with the markers in the lab's Z-up frame (Y up in B = Z in the lab,
    // X forward = lab X, Z right = −lab Y), so --body-from-lab is exercised.
    const auto trial = testing::makeTrial(testing::smoothMotion, 5.0, 60.0, 0.002, 9);
    daemon::MarkerTable table;
    table.dataRate_Hz = 60;
    table.names = {"RSHO", "RELB", "RWRI"};
    table.time_s = trial.input.time_s;
    auto toLab = [](std::vector<algo::Vec3> v) {
      for (auto& p : v) p = {p.x, -p.z, p.y};  // p_lab = R_BLᵀ p_B
      return v;
    };
    table.positions_m = {toLab(trial.input.shoulder_m), toLab(trial.input.elbow_m),
                         toLab(trial.input.hand_m)};
    daemon::writeTrc((dir_ / "lab.trc").string(), table);
    truth_ = trial.truth_rad;
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
  std::vector<algo::JointAngles> truth_;
};

TEST_F(CmdIk, WritesAnglesMotAndReport) {
  const fs::path out = dir_ / "out";
  const CommandRun r = runArmcap("ik --trc " + (dir_ / "lab.trc").string() +
                                     " --shoulder RSHO --elbow RELB --hand RWRI --out " +
                                     out.string() + " --body-from-lab 1 0 0 0 0 1 0 -1 0 --quiet",
                                 dir_);
  ASSERT_EQ(r.exitCode, 0) << r.stderrText;
  EXPECT_TRUE(r.stderrText.empty()) << r.stderrText;
  for (const char* f : {"angles.csv", "angles.mot", "report.json", "markers.trc"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const daemon::AngleTable angles = daemon::readAnglesCsv((out / "angles.csv").string());
  ASSERT_GT(angles.time_s.size(), 140u);  // 5 s at 30 Hz
  // The file's time base is the input's (100 s onwards), angles close to the truth.
  EXPECT_NEAR(angles.time_s.front(), 100.0, 1e-6);
  const algo::JointAngles th = testing::smoothMotion(angles.time_s[60] - 100.0);
  for (int j = 0; j < 4; ++j) EXPECT_NEAR(angles.angles_deg[60][j], algo::rad2deg(th[j]), 3.0);
  std::ifstream reportFile(out / "report.json");
  const nlohmann::json report = nlohmann::json::parse(reportFile);
  EXPECT_NEAR(report["input"]["measured_rate_Hz"].get<double>(), 60.0, 0.1);
  EXPECT_EQ(report["subject"]["side"], "right");
}

TEST_F(CmdIk, ConfigIkTableSetsTheLimitsTheFlagsWinAndTheReportSaysWhereEachWasActive) {
  // [ik] narrows θ3 to ±10° (smoothMotion's θ3 spans −15..35°) and holds (2c) at 50 °/s
  // (its elbow peaks at 75 °/s): both become active, and report.json says where.
  std::ofstream(dir_ / "ik.toml") << "[ik]\nrotation_range_deg = [-10.0, 10.0]\n"
                                     "max_velocity_deg_s = 50.0\nraise_velocity_limit = false\n";
  const std::string base = "ik --trc " + (dir_ / "lab.trc").string() +
                           " --shoulder RSHO --elbow RELB --hand RWRI "
                           "--body-from-lab 1 0 0 0 0 1 0 -1 0 --quiet --config " +
                           (dir_ / "ik.toml").string() + " --out ";
  auto reportOf = [&](const fs::path& out) {
    std::ifstream in(out / "report.json");
    return nlohmann::json::parse(in);
  };
  CommandRun r = runArmcap(base + (dir_ / "a").string(), dir_);
  ASSERT_EQ(r.exitCode, 0) << r.stderrText;
  nlohmann::json report = reportOf(dir_ / "a");
  EXPECT_EQ(report["settings"]["ik"]["joint_ranges_deg"]["shoulder_rotation"],
            nlohmann::json::array({-10.0, 10.0}));
  const nlohmann::json& velocity = report["ik"]["velocity_limit"];
  EXPECT_NEAR(velocity["used_deg_s"].get<double>(), 50.0, 1e-9);
  EXPECT_EQ(velocity["reason"], "configured");
  const nlohmann::json& active = report["ik"]["active_constraints"];
  ASSERT_FALSE(active["joint_range"].empty());
  ASSERT_FALSE(active["velocity"].empty());
  std::size_t rangeSamples = 0;
  for (const nlohmann::json& interval : active["joint_range"]) {
    EXPECT_LE(interval["start_s"].get<double>(), interval["end_s"].get<double>());
    EXPECT_EQ(interval["joints"], nlohmann::json::array({"shoulder_rotation"})) << interval;
    rangeSamples += interval["samples"].get<std::size_t>();
  }
  EXPECT_EQ(rangeSamples, active["joint_range_samples"].get<std::size_t>());
  // A flag wins over the file.
  r = runArmcap(base + (dir_ / "b").string() + " --max-velocity 300", dir_);
  ASSERT_EQ(r.exitCode, 0) << r.stderrText;
  report = reportOf(dir_ / "b");
  EXPECT_NEAR(report["ik"]["velocity_limit"]["used_deg_s"].get<double>(), 300.0, 1e-9);
  EXPECT_TRUE(report["ik"]["active_constraints"]["velocity"].empty());
  // A bad [ik] value: one line naming the file, line and key.
  std::ofstream(dir_ / "bad.toml") << "[ik]\nmax_torque_nm = -1\n";
  r = runArmcap("ik --trc " + (dir_ / "lab.trc").string() +
                    " --shoulder RSHO --elbow RELB --hand RWRI --quiet --out x --config " +
                    (dir_ / "bad.toml").string(),
                dir_);
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.stderrText.find("bad.toml:2: [ik] max_torque_nm: expected a value in (0, 10000], got -1"),
            std::string::npos)
      << r.stderrText;
  EXPECT_EQ(std::count(r.stderrText.begin(), r.stderrText.end(), '\n'), 1) << r.stderrText;
}

TEST_F(CmdIk, MillisecondTimesKeepTheLastFrameAndAWrongHeaderCountIsReported) {
  // 300 frames at 60 Hz with times written to 1 ms, and a header that claims 652 frames.
  daemon::MarkerTable table = daemon::readTrc((dir_ / "lab.trc").string());
  for (double& t : table.time_s) t = std::round(1000 * t) / 1000;
  daemon::writeTrc((dir_ / "ms.trc").string(), table);
  std::ifstream in(dir_ / "ms.trc");
  std::string text(std::istreambuf_iterator<char>(in), {});
  const std::size_t at = text.find("\t300\t3\tmm\t");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 4, "\t652");
  std::ofstream(dir_ / "ms.trc") << text;
  const fs::path out = dir_ / "ms";
  const CommandRun r = runArmcap("ik --trc " + (dir_ / "ms.trc").string() +
                                     " --shoulder RSHO --elbow RELB --hand RWRI --rate 60 "
                                     "--body-from-lab 1 0 0 0 0 1 0 -1 0 --quiet --out " +
                                     out.string(),
                                 dir_);
  ASSERT_EQ(r.exitCode, 0) << r.stderrText;
  EXPECT_NE(r.stderrText.find("warning: "), std::string::npos) << r.stderrText;
  EXPECT_EQ(daemon::readAnglesCsv((out / "angles.csv").string()).time_s.size(), 300u);
  std::ifstream reportFile(out / "report.json");
  const nlohmann::json report = nlohmann::json::parse(reportFile);
  ASSERT_EQ(report["input"]["warnings"].size(), 1u);
  EXPECT_NE(report["input"]["warnings"][0].get<std::string>().find(
                "the header says 652 frames, the file has 300 rows"),
            std::string::npos);
}

TEST_F(CmdIk, BadInputGivesOneLineAndNonZeroExit) {
  const std::string base =
      "ik --trc " + (dir_ / "lab.trc").string() + " --out " + (dir_ / "o").string() + " --quiet";
  CommandRun r = runArmcap(base + " --shoulder RSHO --elbow NOPE --hand RWRI", dir_);
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.stderrText.find("marker 'NOPE' is not in"), std::string::npos) << r.stderrText;
  EXPECT_EQ(std::count(r.stderrText.begin(), r.stderrText.end(), '\n'), 1);
  r = runArmcap(
      base + " --shoulder RSHO --elbow RELB --hand RWRI --body-from-lab 1 2 3 4 5 6 7 8 9", dir_);
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.stderrText.find("not a rotation"), std::string::npos) << r.stderrText;
  r = runArmcap("ik --trc /nonexistent.trc --shoulder a --elbow b --hand c --out x", dir_);
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_EQ(std::count(r.stderrText.begin(), r.stderrText.end(), '\n'), 1) << r.stderrText;
  std::ofstream(dir_ / "broken.trc") << "PathFileType\t4\t(X/Y/Z)\tbroken.trc\nnonsense\n";
  r = runArmcap("ik --trc " + (dir_ / "broken.trc").string() +
                    " --shoulder a --elbow b --hand c --out x --quiet",
                dir_);
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_EQ(std::count(r.stderrText.begin(), r.stderrText.end(), '\n'), 1) << r.stderrText;
}

}  // namespace
}  // namespace armcap
