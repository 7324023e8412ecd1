// The armcap commands' output and exit contract (spec/cli.md, README "The armcap command"),
// each command run with stdout and stderr into files, as a script or CI runs them:
// - stderr not a terminal: no progress and no summary on it, only errors;
// - --quiet: stdout holds the requested output only (eval's table), nothing else.
// Review findings (2026-12-12): process wrote its summary to a redirected stderr, simulate
// --quiet printed two lines.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

#include "armcap_run.h"

namespace armcap {
namespace {

namespace fs = std::filesystem;
using test::armcap;
using test::CommandRun;

std::size_t lines(const std::string& text) { return std::count(text.begin(), text.end(), '\n'); }

bool startsWith(const std::string& text, const std::string& prefix) {
  return text.rfind(prefix, 0) == 0;
}

// One short recording (2 s) and its processed output, made quietly for every test.
class CliContract : public ::testing::Test {
 protected:
  void SetUp() override {
    work_ =
        test::workDir("cli-contract-" +
                      std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    rec_ = (work_ / "rec").string();
    out_ = (work_ / "out").string();
    const CommandRun sim = armcap("simulate --quiet --duration 2 --seed 7 --out " + rec_, work_);
    ASSERT_EQ(sim.exitCode, 0) << sim.err;
    const CommandRun process = armcap("process --quiet " + rec_ + " --out " + out_, work_);
    ASSERT_EQ(process.exitCode, 0) << process.err;
  }
  CommandRun run(const std::string& args) { return armcap(args, work_); }
  std::string ikArgs() const {
    return "ik --trc " + out_ + "/markers.trc --shoulder shoulder --elbow elbow --hand hand";
  }
  std::string evalArgs() const {
    return "eval --truth " + rec_ + "/truth.csv --estimate " + out_ + "/angles.csv";
  }

  fs::path work_;
  std::string rec_, out_;
};

TEST_F(CliContract, QuietPrintsNothingButTheRequestedOutput) {
  CommandRun r = run("simulate --quiet --duration 0.5 --out " + (work_ / "rec2").string());
  EXPECT_EQ(r.exitCode, 0);
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(r.err, "");
  r = run("process --quiet " + rec_ + " --out " + (work_ / "out2").string());
  EXPECT_EQ(r.exitCode, 0);
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(r.err, "");
  r = run(ikArgs() + " --quiet --out " + (work_ / "ik").string());
  EXPECT_EQ(r.exitCode, 0);
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(r.err, "");
  r = run("markers --quiet --out " + (work_ / "sheet.svg").string());
  EXPECT_EQ(r.exitCode, 0);
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(r.err, "");
  EXPECT_TRUE(fs::is_regular_file(work_ / "sheet.svg"));
  // eval's table (or JSON) is what it is run for: it is the requested output.
  r = run(evalArgs());
  EXPECT_EQ(r.exitCode, 0);
  EXPECT_EQ(r.err, "");
  EXPECT_NE(r.out.find("\nmean "), std::string::npos) << r.out;
  r = run(evalArgs() + " --json");
  EXPECT_EQ(r.exitCode, 0);
  EXPECT_EQ(r.err, "");
  EXPECT_FALSE(nlohmann::json::parse(r.out, nullptr, false).is_discarded()) << r.out;
}

TEST_F(CliContract, WithStderrNotATerminalSummariesGoToStdoutAndStderrStaysEmpty) {
  CommandRun r = run("simulate --duration 0.5 --out " + (work_ / "rec2").string());
  EXPECT_EQ(r.exitCode, 0);
  EXPECT_EQ(r.err, "");
  EXPECT_EQ(lines(r.out), 2u) << r.out;
  EXPECT_TRUE(startsWith(r.out, "wrote ")) << r.out;
  r = run("process " + rec_ + " --out " + (work_ / "out2").string());
  EXPECT_EQ(r.exitCode, 0);
  EXPECT_EQ(r.err, "");
  EXPECT_EQ(lines(r.out), 1u) << r.out;
  EXPECT_NE(r.out.find(" frames at "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("wrote " + (work_ / "out2").string()), std::string::npos) << r.out;
  r = run(ikArgs() + " --out " + (work_ / "ik").string());
  EXPECT_EQ(r.exitCode, 0);
  EXPECT_EQ(r.err, "");
  EXPECT_EQ(lines(r.out), 4u) << r.out;
  EXPECT_NE(r.out.find("\nwrote "), std::string::npos) << r.out;
  r = run("markers --out " + (work_ / "sheet.svg").string());
  EXPECT_EQ(r.exitCode, 0);
  EXPECT_EQ(r.err, "");
  EXPECT_EQ(lines(r.out), 1u) << r.out;
  EXPECT_TRUE(startsWith(r.out, "wrote ")) << r.out;
}

}  // namespace
}  // namespace armcap
