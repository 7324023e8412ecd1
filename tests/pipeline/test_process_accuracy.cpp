// `armcap process` end to end: simulate -> process -> eval on shortened trials of the paper's
// protocol (targets of Table I with margin), the Fig. 5 occlusion, where the subject comes from
// (flags, subject.json, --config), and its error paths.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>
#include <array>

#include "armcap_run.h"

namespace armcap {
namespace {

namespace fs = std::filesystem;

using test::armcap;
using test::CommandRun;
using test::workDir;

// simulate -> process -> eval --json; returns the eval JSON.
nlohmann::json simulateProcessEval(const fs::path& work, const std::string& simulateArgs) {
  const CommandRun sim =
      armcap("simulate --out " + (work / "rec").string() + " --quiet " + simulateArgs, work);
  EXPECT_EQ(sim.exitCode, 0) << sim.err;
  const CommandRun process = armcap(
      "process " + (work / "rec").string() + " --out " + (work / "out").string() + " --quiet",
      work);
  EXPECT_EQ(process.exitCode, 0) << process.err;
  const CommandRun eval = armcap("eval --json --truth " + (work / "rec/truth.csv").string() +
                                     " --estimate " + (work / "out/angles.csv").string(),
                                 work);
  EXPECT_EQ(eval.exitCode, 0) << eval.err;
  return nlohmann::json::parse(eval.out, nullptr, false);
}

const char* kJoints[4] = {"shoulder_flexion", "shoulder_abduction", "shoulder_rotation",
                          "elbow_flexion"};

TEST(ProcessAccuracy, ShortTrialMeetsTheTableOneTargetsWithMargin) {
  // Target over the 8 full trials: RMS <= 2.0 deg and r >= 0.97 for every joint (the paper:
  // 3.0-4.6 deg, r 0.88-0.96). One 14 s trial here, asserted with margin.
  const fs::path work = workDir("trial");
  const nlohmann::json eval =
      simulateProcessEval(work, "--subject 3 --trial 2 --seed 302 --duration 14");
  ASSERT_FALSE(eval.is_discarded());
  for (const char* joint : kJoints) {
    const nlohmann::json& j = eval["joints"][joint];
    std::printf("%-20s RMS %.2f deg  NRMS %.2f %%  r %.4f\n", joint, j["rms_deg"].get<double>(),
                j["nrms_percent"].get<double>(), j["pearson_r"].get<double>());
    EXPECT_LE(j["rms_deg"].get<double>(), 1.6) << joint;
    EXPECT_GE(j["pearson_r"].get<double>(), 0.98) << joint;
  }
  // report.json carries the tracking section with per-marker fractions summing to 1.
  std::ifstream in(work / "out/report.json");
  const nlohmann::json report = nlohmann::json::parse(in, nullptr, false);
  ASSERT_FALSE(report.is_discarded());
  const nlohmann::json& tracking = report["tracking"];
  EXPECT_GT(tracking["input_frames"].get<int>(), 350);
  EXPECT_NEAR(tracking["measured_rate_Hz"].get<double>(), 28.5, 2.0);
  for (const char* marker : {"shoulder", "elbow", "hand"}) {
    const nlohmann::json& m = tracking["markers"][marker];
    EXPECT_NEAR(m["detected"].get<double>() + m["tracked"].get<double>() + m["lost"].get<double>(),
                1.0, 1e-9)
        << marker;
    EXPECT_LT(m["lost"].get<double>(), 0.1) << marker;
  }
}

// time_s and the four angles of an angles.csv (truth.csv has the same layout); empty cells NaN.
std::vector<std::array<double, 5>> readAngles(const fs::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  std::vector<std::array<double, 5>> rows;
  while (std::getline(in, line)) {
    std::array<double, 5> row{};
    std::size_t start = 0;
    for (int k = 0; k < 5; ++k) {
      const std::size_t end = std::min(line.find(',', start), line.size());
      const std::string cell = line.substr(start, end - start);
      row[k] = cell.empty() ? std::nan("") : std::stod(cell);
      start = end + 1;
    }
    rows.push_back(row);
  }
  return rows;
}

// Largest |estimate - truth| of joint k (1..4) over the truth's samples in [t0, t1], the
// estimate interpolated linearly at the truth's times.
double maxErrorIn(const std::vector<std::array<double, 5>>& truth,
                  const std::vector<std::array<double, 5>>& estimate, int k, double t0,
                  double t1) {
  double worst = 0;
  std::size_t e = 1;
  for (const auto& row : truth) {
    if (row[0] < t0 || row[0] > t1) continue;
    while (e + 1 < estimate.size() && estimate[e][0] < row[0]) ++e;
    const auto& a = estimate[e - 1];
    const auto& b = estimate[e];
    const double w = (row[0] - a[0]) / (b[0] - a[0]);
    const double value = a[k] + w * (b[k] - a[k]);
    if (!std::isfinite(value)) return std::nan("");
    worst = std::max(worst, std::abs(value - row[k]));
  }
  return worst;
}

TEST(ProcessAccuracy, ElbowCoveredFor150FramesIsBridgedByTheOcclusionIk) {
  // Paper Fig. 5: the elbow marker hidden for 150 frames (5 s). Its samples are lost and left
  // to the occlusion IK (cost 3 with pins 4a, 4b). With the hand alone the shoulder rotation
  // is the one joint left to the swivel reference (the swivel seen with the hand near the
  // same place, IkSettings::occlusionSwivelRadius_m). Targets: rotation within 8 deg at
  // every sample of the hidden span, mean RMS over the joints <= 1.5 deg. Measured over the
  // 16 s: RMS 0.40 / 0.48 / 1.69 / 0.85 deg (mean 0.86), r >= 0.993, rotation at most 6.37
  // deg off while hidden (the whole 42 s trial, hidden 12-17 s: 4.84 deg; the swivel blended
  // between the ends alone gave 4.69 deg RMS here and 9.7 deg at worst on the whole trial).
  const fs::path work = workDir("occlusion");
  const nlohmann::json eval = simulateProcessEval(
      work, "--subject 1 --trial 1 --seed 101 --duration 16 --occlude elbow:8:13");
  ASSERT_FALSE(eval.is_discarded());
  EXPECT_LE(eval["mean"]["rms_deg"].get<double>(), 1.5);
  const double worstRotation_deg = maxErrorIn(readAngles(work / "rec/truth.csv"),
                                              readAngles(work / "out/angles.csv"), 3, 8.0, 13.0);
  std::printf("shoulder_rotation at most %.2f deg off while the elbow is hidden\n",
              worstRotation_deg);
  EXPECT_LE(worstRotation_deg, 8.0);
  const double maxRms_deg[4] = {1.0, 1.0, 2.5, 1.5};
  const double minR[4] = {0.99, 0.99, 0.98, 0.99};
  for (int k = 0; k < 4; ++k) {
    const nlohmann::json& j = eval["joints"][kJoints[k]];
    std::printf("%-20s RMS %.2f deg  r %.4f\n", kJoints[k], j["rms_deg"].get<double>(),
                j["pearson_r"].get<double>());
    EXPECT_LE(j["rms_deg"].get<double>(), maxRms_deg[k]) << kJoints[k];
    EXPECT_GE(j["pearson_r"].get<double>(), minR[k]) << kJoints[k];
  }
  std::ifstream in(work / "out/report.json");
  const nlohmann::json report = nlohmann::json::parse(in, nullptr, false);
  const nlohmann::json& elbow = report["tracking"]["markers"]["elbow"];
  EXPECT_GE(elbow["lost"].get<double>(), 140.0 / 480);
  EXPECT_GE(elbow["samples_left_to_occlusion_ik"].get<int>(), 140);
}

nlohmann::json readJson(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in, nullptr, false);
}

// `armcap process REC --out WORK/OUT --quiet ARGS`, which must succeed; its report.json.
nlohmann::json processReport(const std::string& rec, const fs::path& work, const std::string& out,
                             const std::string& args) {
  const CommandRun run =
      armcap("process " + rec + " --out " + (work / out).string() + " --quiet " + args, work);
  EXPECT_EQ(run.exitCode, 0) << run.err;
  return readJson(work / out / "report.json");
}

// Review finding (2026-12-12): `--config config/armcapd.toml`, whose [subject] sets every key
// (side "right", 1.75 m, 75 kg...), replaced a left-arm recording's subject.json and the arm
// was solved as a right arm (abduction RMS 25 deg, r -1.0). Now, per key: flags, then
// subject.json, then the config's [subject], then the defaults.
TEST(ProcessSubject, RecordingSubjectJsonWinsOverTheConfigAndFlagsWinOverBoth) {
  const fs::path work = workDir("subject");
  const std::string config = std::string(ARMCAP_TEST_DATA_DIR) + "/../../config/armcapd.toml";
  const std::string rec = (work / "rec").string();
  const CommandRun sim =
      armcap("simulate --out " + rec +
                 " --quiet --side left --subject 3 --trial 2 --seed 302 --duration 14",
             work);
  ASSERT_EQ(sim.exitCode, 0) << sim.err;
  const nlohmann::json report = processReport(rec, work, "out", "--config " + config);
  ASSERT_FALSE(report.is_discarded());
  const CommandRun eval = armcap(
      "eval --json --truth " + rec + "/truth.csv --estimate " + (work / "out/angles.csv").string(),
      work);
  ASSERT_EQ(eval.exitCode, 0) << eval.err;
  const nlohmann::json agreement = nlohmann::json::parse(eval.out, nullptr, false);
  ASSERT_FALSE(agreement.is_discarded()) << eval.out;
  // The trial and tolerances of ShortTrialMeetsTheTableOneTargetsWithMargin, on the left arm:
  // measured RMS 0.10 / 0.30 / 1.50 / 0.66 deg, r >= 0.995 (with the bug: abduction 25 deg,
  // r -1.0).
  for (const char* joint : kJoints) {
    const nlohmann::json& j = agreement["joints"][joint];
    std::printf("%-20s RMS %.2f deg  r %.4f\n", joint, j["rms_deg"].get<double>(),
                j["pearson_r"].get<double>());
    EXPECT_LE(j["rms_deg"].get<double>(), 1.6) << joint;
    EXPECT_GE(j["pearson_r"].get<double>(), 0.98) << joint;
  }
  EXPECT_EQ(report["subject"]["side"], "left");
  const nlohmann::json& source = report["subject_source"];
  EXPECT_EQ(source["side"], "subject.json");
  EXPECT_EQ(source["upper_arm_length_m"], "subject.json");
  EXPECT_EQ(source["forearm_length_m"], "subject.json");
  EXPECT_EQ(source["height_m"], "subject.json");
  EXPECT_EQ(source["mass_kg"], "subject.json");
  EXPECT_EQ(source["sex"], "config");  // simulate writes no sex: the config's "male"
  // The simulator's true lengths (subject.json), not the config's 0 (= estimate).
  std::ifstream subjectFile(rec + "/subject.json");
  const nlohmann::json truthSubject = nlohmann::json::parse(subjectFile, nullptr, false);
  ASSERT_FALSE(truthSubject.is_discarded());
  EXPECT_EQ(report["segment_lengths"]["upper_arm"]["source"], "measured");
  EXPECT_NEAR(report["segment_lengths"]["upper_arm"]["length_m"].get<double>(),
              truthSubject["upper_arm_length_m"].get<double>(), 1e-9);
  EXPECT_NEAR(report["subject"]["height_m"].get<double>(), truthSubject["height_m"].get<double>(),
              1e-9);

  // A flag still overrides subject.json (and the config), key by key.
  const nlohmann::json flaggedReport =
      processReport(rec, work, "flagged", "--side right --mass 60 --config " + config);
  ASSERT_FALSE(flaggedReport.is_discarded());
  EXPECT_EQ(flaggedReport["subject"]["side"], "right");
  EXPECT_NEAR(flaggedReport["subject"]["mass_kg"].get<double>(), 60.0, 1e-12);
  EXPECT_EQ(flaggedReport["subject_source"]["side"], "command line");
  EXPECT_EQ(flaggedReport["subject_source"]["mass_kg"], "command line");
  EXPECT_EQ(flaggedReport["subject_source"]["height_m"], "subject.json");

  // Without subject.json the config's [subject] is what is left above the defaults.
  fs::remove(work / "rec/subject.json");
  const std::string noSubject = (work / "no-subject.toml").string();
  std::ofstream(noSubject) << "[subject]\nside = \"left\"\nheight_m = 1.62\n";
  const nlohmann::json configReport = processReport(rec, work, "config", "--config " + noSubject);
  ASSERT_FALSE(configReport.is_discarded());
  EXPECT_EQ(configReport["subject"]["side"], "left");
  EXPECT_NEAR(configReport["subject"]["height_m"].get<double>(), 1.62, 1e-12);
  EXPECT_EQ(configReport["subject_source"]["side"], "config");
  EXPECT_EQ(configReport["subject_source"]["height_m"], "config");
  EXPECT_EQ(configReport["subject_source"]["mass_kg"], "default");
  EXPECT_EQ(configReport["subject_source"]["upper_arm_length_m"], "default");
  EXPECT_EQ(configReport["segment_lengths"]["upper_arm"]["source"], "estimated");
}

// The angle of the rotation between two row-major 3x3 rotations, degrees.
double rotationAngle_deg(const nlohmann::json& a, const nlohmann::json& b) {
  double trace = 0;  // trace(A B^T)
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) trace += a[3 * r + c].get<double>() * b[3 * r + c].get<double>();
  return std::acos(std::max(-1.0, std::min(1.0, (trace - 1) / 2))) * 180 / 3.14159265358979;
}

// A recording without body_from_camera (a live camera's, or one recorded before the box
// measured its mounting): `armcap process` measures gravity on the depth planes of its first
// seconds and keeps the default's yaw. The paper's placement (tilt 20 deg, no floor in view)
// leaves only the wall behind: the tilt is measured, the roll is the default's (and the
// simulator's) 0. Measured on this 6 s clip: tilt 19.95 deg, mounting 0.05 deg from the
// truth, per joint RMS within 0.01 deg of the true mounting's (default mounting: 8-14 deg
// worse in abduction and rotation, tests/pipeline/mounting_table.sh).
TEST(ProcessMounting, WithoutBodyFromCameraGravityFromTheDepthPlanesGivesTheTrueAccuracy) {
  const fs::path work = workDir("mounting");
  const std::string rec = (work / "rec").string();
  const CommandRun sim = armcap(
      "simulate --out " + rec + " --quiet --subject 3 --trial 2 --seed 302 --duration 6 --tilt 20",
      work);
  ASSERT_EQ(sim.exitCode, 0) << sim.err;
  const nlohmann::json trueReport = processReport(rec, work, "true", "");
  ASSERT_FALSE(trueReport.is_discarded());
  EXPECT_EQ(trueReport["tracking"]["mounting"]["source"], "camera.json");
  EXPECT_EQ(trueReport["tracking"]["mounting"]["status"], "calibrated");
  EXPECT_FALSE(trueReport["tracking"]["mounting"].contains("gravity"));
  // The camera stands where the install guide puts it for 20 deg: the whole reach in view.
  for (const char* marker : {"shoulder", "elbow", "hand"})
    EXPECT_EQ(trueReport["tracking"]["markers"][marker]["out_of_view"], 0.0) << marker;

  nlohmann::json camera = readJson(work / "rec/camera.json");
  ASSERT_TRUE(camera.contains("body_from_camera"));
  nlohmann::json truth = nlohmann::json::array();
  for (const auto& row : camera["body_from_camera"])
    for (const auto& v : row) truth.push_back(v);
  camera.erase("body_from_camera");
  std::ofstream(work / "rec/camera.json") << camera.dump();
  const nlohmann::json report = processReport(rec, work, "gravity", "");
  ASSERT_FALSE(report.is_discarded());
  const nlohmann::json& mounting = report["tracking"]["mounting"];
  EXPECT_EQ(mounting["source"], "gravity (depth planes)");
  EXPECT_EQ(report["tracking"]["body_from_camera_source"], "gravity (depth planes)");
  EXPECT_EQ(mounting["status"], "gravity only: tilt measured, roll and yaw assumed (not calibrated)");
  EXPECT_EQ(mounting["calibrated"], false);
  EXPECT_NEAR(mounting["tilt_deg"].get<double>(), 20.0, 1.0);
  const nlohmann::json& gravity = mounting["gravity"];
  EXPECT_EQ(gravity["status"], "tilt only");
  EXPECT_NEAR(gravity["tilt_deg"].get<double>(), 20.0, 1.0);
  EXPECT_LT(gravity["tilt_uncertainty_deg"].get<double>(), 1.5);
  EXPECT_GE(gravity["planes_used"].size(), 1u);
  const double error_deg =
      rotationAngle_deg(report["tracking"]["body_from_camera"], truth);
  std::printf("gravity-only mounting: tilt %.2f deg, %.3f deg from the true mounting\n",
              gravity["tilt_deg"].get<double>(), error_deg);
  EXPECT_LT(error_deg, 1.0);

  const auto evalOf = [&](const std::string& out) {
    const CommandRun eval = armcap("eval --json --truth " + rec + "/truth.csv --estimate " +
                                       (work / out / "angles.csv").string(),
                                   work);
    EXPECT_EQ(eval.exitCode, 0) << eval.err;
    return nlohmann::json::parse(eval.out, nullptr, false);
  };
  const nlohmann::json withTruth = evalOf("true"), withGravity = evalOf("gravity");
  for (const char* joint : kJoints) {
    const double t = withTruth["joints"][joint]["rms_deg"].get<double>();
    const double g = withGravity["joints"][joint]["rms_deg"].get<double>();
    std::printf("%-20s RMS %.2f deg with the true mounting, %.2f with gravity only\n", joint, t, g);
    EXPECT_NEAR(g, t, 0.3) << joint;
  }
}

TEST(ProcessErrors, BadRecordingsAndSettingsGiveOneLineAndNonZeroExit) {
  const fs::path work = workDir("errors");
  const fs::path rec = work / "rec";
  fs::create_directories(rec);
  // No camera.json.
  CommandRun r = armcap("process " + rec.string() + " --out " + (work / "out").string(), work);
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("camera.json"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  // A listed image that does not exist.
  std::ofstream(rec / "camera.json")
      << R"({"width":640,"height":480,"fx":525,"fy":525,"cx":319.5,"cy":239.5,"depth_factor":1000})";
  std::ofstream(rec / "rgb.txt") << "0.0 rgb/0.png\n";
  std::ofstream(rec / "depth.txt") << "0.0 depth/0.png\n";
  r = armcap("process " + rec.string() + " --out " + (work / "out").string(), work);
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("rgb/0.png"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  // Impossible settings.
  r = armcap("process " + rec.string() + " --out x --side up", work);
  EXPECT_EQ(r.exitCode, 2) << r.err;
  r = armcap("process " + rec.string() + " --out x --upper-arm-length 3", work);
  EXPECT_EQ(r.exitCode, 2) << r.err;
  std::ofstream(work / "bad.toml") << "[tracker]\nroi_upsample = 0\n";
  r = armcap("process " + rec.string() + " --out x --config " + (work / "bad.toml").string(), work);
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("bad.toml:2: [tracker] roi_upsample"), std::string::npos) << r.err;
  std::ofstream(work / "unknown.toml") << "[depth]\nsampling = \"mean\"\n";
  r = armcap("process " + rec.string() + " --out x --config " + (work / "unknown.toml").string(),
             work);
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("[depth] sampling"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace armcap
