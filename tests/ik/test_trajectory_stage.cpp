// The trajectory stage (daemon_pipeline): jittery timestamps in, angles and report.json out.
#include <armcap/daemon/formats.h>
#include <armcap/daemon/trajectory_pipeline.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <tuple>
#include <utility>

#include <unistd.h>

#include "ik_synthetic.h"

namespace armcap {
namespace {

namespace fs = std::filesystem;

// A Kinect-like session: 25-30 Hz with jitter, 4 mm noise, a 3-frame elbow dropout (filled)
// and a 1.5 s elbow occlusion (left to the IK).
daemon::TrajectoryInput kinectLikeInput(std::vector<double>& truthTime,
                                        std::vector<algo::JointAngles>& truth) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> period(1 / 30.0, 1 / 25.0);
  std::normal_distribution<double> noise(0.0, 0.004);
  const algo::ArmLengths lengths{0.31, 0.36};
  const algo::Vec3 shoulder{0.1, 1.2, -0.2};
  daemon::TrajectoryInput in;
  in.source = "synthetic";
  double t = 1000.0;
  for (int i = 0; i < 600; ++i, t += period(rng)) {
    const algo::JointAngles th = testing::smoothMotion(t - 1000.0);
    const algo::ArmPoints p = algo::forwardKinematics(th, lengths, algo::Side::Right);
    auto at = [&](const algo::Vec3& v) {
      return algo::Vec3{shoulder.x + v.x + noise(rng), shoulder.y + v.y + noise(rng),
                        shoulder.z + v.z + noise(rng)};
    };
    in.time_s.push_back(t);
    in.shoulder_m.push_back(at({0, 0, 0}));
    in.elbow_m.push_back(at(p.elbow));
    in.hand_m.push_back(at(p.hand));
    truthTime.push_back(t);
    truth.push_back(th);
  }
  for (int i = 100; i < 103; ++i) in.elbow_m[i] = algo::kMissingVec3;
  for (int i = 300; i < 342; ++i) in.elbow_m[i] = algo::kMissingVec3;
  return in;
}

TEST(TrajectoryStage, KinectLikeSessionGivesAnglesAndAFullReport) {
  std::vector<double> truthTime;
  std::vector<algo::JointAngles> truth;
  daemon::TrajectoryInput in = kinectLikeInput(truthTime, truth);
  const daemon::TrajectoryResult r = daemon::runTrajectoryStage(in);
  EXPECT_DOUBLE_EQ(r.grid.rate_Hz, 30.0);
  EXPECT_DOUBLE_EQ(r.grid.start_s, in.time_s.front());  // the recording's own time base
  EXPECT_NEAR(r.measuredRate_Hz, 27.3, 1.0);
  EXPECT_NEAR(r.lengths.lengths.upperArm_m, 0.31, 0.005);
  EXPECT_NEAR(r.lengths.lengths.forearm_m, 0.36, 0.005);
  EXPECT_EQ(r.gapFill[1].gapsFilled, 1u);

  // Angles against the truth at the grid times (truth is smooth: evaluate it directly).
  const auto angles = daemon::anglesDeg(r);
  std::array<double, 4> sumSq{};
  std::size_t count = 0;
  for (std::size_t i = 0; i < angles.size(); ++i) {
    const algo::JointAngles th = testing::smoothMotion(r.grid.time_s(i) - 1000.0);
    if (!std::isfinite(angles[i][0])) continue;
    ++count;
    for (int j = 0; j < 4; ++j) sumSq[j] += std::pow(angles[i][j] - algo::rad2deg(th[j]), 2);
  }
  std::printf("stage on a 25-30 Hz session: RMS %.2f %.2f %.2f %.2f deg over %zu samples\n",
              std::sqrt(sumSq[0] / count), std::sqrt(sumSq[1] / count), std::sqrt(sumSq[2] / count),
              std::sqrt(sumSq[3] / count), count);
  for (double s : sumSq) EXPECT_LT(std::sqrt(s / count), 3.0);

  const nlohmann::json report = nlohmann::json::parse(daemon::trajectoryReportJson(r));
  EXPECT_EQ(report["input"]["frames"], 600);
  EXPECT_EQ(report["segment_lengths"]["upper_arm"]["source"], "estimated");
  EXPECT_EQ(report["gap_filling"]["elbow"]["gaps_filled"], 1);
  EXPECT_EQ(report["gap_filling"]["elbow"]["occlusions"].size(), 1u);
  EXPECT_EQ(report["ik"]["occlusions"].size(), 1u);
  EXPECT_EQ(report["ik"]["occlusions"][0]["marker"], "elbow");
  EXPECT_TRUE(report["ik"]["residuals_mm"]["hand"]["rms"].is_number());
  EXPECT_TRUE(report["ik"]["velocity_limit"]["raised"].is_boolean());
  EXPECT_GT(report["range_of_motion"]["elbow_flexion"]["range_deg"].get<double>(), 60.0);
  EXPECT_TRUE(report["timings_s"]["ik"].is_number());
  EXPECT_EQ(report["settings"]["resample_rate_Hz"], 30.0);
  EXPECT_FALSE(report.contains("tracking"));
  EXPECT_FALSE(report["armcap_version"].get<std::string>().empty());

  daemon::TrajectoryResult withTracking = r;
  withTracking.tracking = daemon::TrackingSummary{600, {{"elbow", 0.9, 0.05, 0.05}}};
  const auto tracked = nlohmann::json::parse(daemon::trajectoryReportJson(withTracking));
  EXPECT_DOUBLE_EQ(tracked["tracking"]["markers"]["elbow"]["detected"], 0.9);
}

TEST(TrajectoryStage, WritesFilesThatTheReadersAccept) {
  std::vector<double> truthTime;
  std::vector<algo::JointAngles> truth;
  daemon::TrajectoryInput in = kinectLikeInput(truthTime, truth);
  in.subject.upperArm_m = 0.31;
  in.subject.forearm_m = 0.36;
  const daemon::TrajectoryResult r = daemon::runTrajectoryStage(in);
  EXPECT_EQ(r.lengths.upperArm.source, algo::LengthSource::Measured);
  const fs::path dir = fs::temp_directory_path() / ("armcap_stage_" + std::to_string(getpid()));
  daemon::writeTrajectoryOutputs(r, dir.string());
  const daemon::AngleTable csv = daemon::readAnglesCsv((dir / "angles.csv").string());
  EXPECT_EQ(csv.time_s.size(), r.grid.count);
  EXPECT_NEAR(csv.angles_deg[10][3], daemon::anglesDeg(r)[10][3], 1e-3);
  const daemon::AngleTable mot = daemon::readAngleFile((dir / "angles.mot").string());
  EXPECT_NEAR(mot.angles_deg[10][1], daemon::anglesDeg(r)[10][1], 1e-3);
  const daemon::MarkerTable trc = daemon::readTrc((dir / "markers.trc").string());
  EXPECT_EQ(trc.names.size(), 3u);
  EXPECT_EQ(trc.frameCount(), r.grid.count);
  EXPECT_TRUE(fs::exists(dir / "report.json"));
  fs::remove_all(dir);
}

TEST(TrajectoryStage, ReportTotalIsTheWholeRunsWithEveryStepListed) {
  // report.json's timings_s.total was the trajectory stage's own (0.169 s beside a 25.9 s
  // decode): it is the whole run's, every step listed plus what no step covers.
  std::vector<double> truthTime;
  std::vector<algo::JointAngles> truth;
  const daemon::TrajectoryInput in = kinectLikeInput(truthTime, truth);
  const auto before = std::chrono::steady_clock::now();
  daemon::TrajectoryResult r = daemon::runTrajectoryStage(in);
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - before).count();
  auto stepsAndTotal = [](const daemon::TrajectoryResult& result) {
    const nlohmann::json report = nlohmann::json::parse(daemon::trajectoryReportJson(result));
    double sum_s = 0.0;
    for (const auto& [stage, seconds] : report["timings_s"].items())
      if (stage != "total") sum_s += seconds.get<double>();
    return std::pair<double, double>{sum_s, report["timings_s"]["total"].get<double>()};
  };
  // The file sums the steps in another order than the stage: 1e-12 s of round-off allowed.
  auto [steps_s, total_s] = stepsAndTotal(r);
  EXPECT_GT(steps_s, 0.0);
  EXPECT_GE(total_s, steps_s - 1e-12);
  EXPECT_LE(total_s, wall_s);  // measured inside the call
  EXPECT_DOUBLE_EQ(total_s, daemon::totalTime_s(r));

  // `armcap process` lists its own steps before the stage's: the total covers them.
  const double stageTotal_s = total_s;
  r.timings.insert(r.timings.begin(),
                   {{"decode", 25.9}, {"tracking", 3.1}, {"depth_lifting", 1.2}});
  std::tie(steps_s, total_s) = stepsAndTotal(r);
  EXPECT_GE(total_s, steps_s - 1e-12);
  EXPECT_GE(total_s, 25.9 + 3.1 + 1.2);
  EXPECT_NEAR(total_s, stageTotal_s + 25.9 + 3.1 + 1.2, 1e-9);
}

TEST(TrajectoryStage, BadInputIsOneClearError) {
  std::vector<double> truthTime;
  std::vector<algo::JointAngles> truth;
  daemon::TrajectoryInput in = kinectLikeInput(truthTime, truth);
  daemon::TrajectoryInput shortHand = in;
  shortHand.hand_m.pop_back();
  EXPECT_THROW(daemon::runTrajectoryStage(shortHand), std::invalid_argument);
  daemon::TrajectoryInput noShoulder = in;
  for (auto& p : noShoulder.shoulder_m) p = algo::kMissingVec3;
  EXPECT_THROW(daemon::runTrajectoryStage(noShoulder), std::invalid_argument);
  daemon::TrajectoryInput backwards = in;
  std::swap(backwards.time_s[5], backwards.time_s[6]);
  try {
    daemon::runTrajectoryStage(backwards);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sample 6"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace armcap
