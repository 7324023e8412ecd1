// armcap ik: the constrained IK (plus resampling, gap filling, filtering) on marker
// trajectories from any motion-capture system (daemon/armcap/cli.md), read from a TRC file.
#include <armcap/daemon/formats.h>
#include <armcap/daemon/process_pipeline.h>
#include <armcap/daemon/settings.h>
#include <armcap/daemon/trajectory_pipeline.h>

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "cli_common.h"
#include "commands.h"

namespace armcap::cli {
namespace {

// A marker argument: one name, or names joined by '+' for their midpoint (e.g. the
// epicondyles "EPICl+EPICm" as the elbow), missing where any of them is missing.
std::vector<algo::Vec3> markerSeries(const daemon::MarkerTable& table, const std::string& spec,
                                     const std::string& file, std::string& error) {
  std::vector<std::size_t> indices;
  std::stringstream names(spec);
  for (std::string name; std::getline(names, name, '+');) {
    const std::size_t index = table.indexOf(name);
    if (index == daemon::MarkerTable::npos) {
      std::string known;
      for (std::size_t i = 0; i < table.names.size() && i < 12; ++i)
        known += (i ? ", " : "") + table.names[i];
      if (table.names.size() > 12) known += ", ...";
      error = "marker '" + name + "' is not in " + file + " (it has: " + known + ")";
      return {};
    }
    indices.push_back(index);
  }
  std::vector<algo::Vec3> out(table.frameCount(), algo::Vec3{});
  for (std::size_t f = 0; f < table.frameCount(); ++f) {
    for (std::size_t index : indices) {
      const algo::Vec3& p = table.positions_m[index][f];
      out[f].x += p.x / indices.size();
      out[f].y += p.y / indices.size();
      out[f].z += p.z / indices.size();
    }
  }
  return out;
}

// --body-from-lab must be a rotation: orthonormal rows and determinant +1 (to 1e-3).
bool isRotation(const algo::Mat3& r) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double dot = 0;
      for (int k = 0; k < 3; ++k) dot += r[3 * i + k] * r[3 * j + k];
      if (std::fabs(dot - (i == j ? 1.0 : 0.0)) > 1e-3) return false;
    }
  const double det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) +
                     r[2] * (r[3] * r[7] - r[4] * r[6]);
  return std::fabs(det - 1.0) < 1e-3;
}

void rotate(std::vector<algo::Vec3>& series, const algo::Mat3& r) {
  for (algo::Vec3& p : series)
    p = {r[0] * p.x + r[1] * p.y + r[2] * p.z, r[3] * p.x + r[4] * p.y + r[5] * p.z,
         r[6] * p.x + r[7] * p.y + r[8] * p.z};
}

}  // namespace

int runIk(int argc, char** argv) {
  CLI::App app{
      "Constrained inverse kinematics (Bonnet et al. II.C) on marker trajectories already in "
      "the body frame (X forward, Y up, Z right; --body-from-lab otherwise): resampling, gap "
      "filling, zero-phase low-pass, then the IK. Writes angles.csv, angles.mot, markers.trc "
      "and report.json into --out.",
      argv[0]};
  std::string trcPath, shoulderName, elbowName, handName, outDir, side = "right", sex, configPath;
  std::vector<double> bodyFromLab;
  double upperArm_m = algo::kNaN, forearm_m = algo::kNaN, height_m = algo::kNaN,
         mass_kg = algo::kNaN;
  bool quiet = false, noFilter = false, noTorque = false, noRaise = false;
  daemon::TrajectorySettings settings;
  double maxVelocity_degps = algo::rad2deg(settings.ik.maxJointVelocity_radps);

  app.add_option("--trc", trcPath, "marker file: OpenSim .trc (a Vicon Nexus .csv also works)")
      ->required()
      ->check(existingInput());
  app.add_option("--shoulder", shoulderName, "shoulder marker name (A+B: midpoint)")->required();
  app.add_option("--elbow", elbowName, "elbow marker name (A+B: midpoint)")->required();
  app.add_option("--hand", handName, "hand marker name (A+B: midpoint)")->required();
  app.add_option("--out", outDir, "output directory (created if needed)")->required();
  app.add_option("--body-from-lab", bodyFromLab,
                 "3x3 rotation, 9 numbers row by row, taking the file's lab axes to the body "
                 "frame: p_body = R p_lab")
      ->expected(9);
  app.add_option("--side", side, "arm side")->check(sideNameCheck())->capture_default_str();
  app.add_option("--upper-arm-length", upperArm_m,
                 "l1, shoulder to elbow marker, m (default: estimated)")
      ->check(CLI::Range(0.05, 1.0));
  app.add_option("--forearm-length", forearm_m, "l2, elbow to hand marker, m (default: estimated)")
      ->check(CLI::Range(0.05, 1.0));
  app.add_option("--height", height_m, "stature, m (default 1.75)")->check(CLI::Range(0.5, 2.5));
  app.add_option("--mass", mass_kg, "body mass, kg (default 75)")->check(CLI::Range(10.0, 300.0));
  app.add_option("--sex", sex, "for the anthropometric tables (default male)")
      ->check(CLI::IsMember({"male", "female"}));
  app.add_option("--rate", settings.signal.resample.rate_Hz, "resampling rate, Hz")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 1000.0));
  app.add_option("--max-gap", settings.signal.gapFill.maxGap_samples,
                 "gaps shorter than this many samples are spline-filled")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app.add_option("--cutoff", settings.signal.lowPass.cutoff_Hz, "low-pass cutoff, Hz")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--filter-order", settings.signal.lowPass.order, "Butterworth order per pass")
      ->capture_default_str()
      ->check(CLI::Range(1, 12));
  app.add_flag("--no-filter", noFilter, "skip the low-pass");
  app.add_option("--max-velocity", maxVelocity_degps, "joint velocity limit (2c), deg/s")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag("--strict-velocity", noRaise,
               "never raise the velocity limit, even for movements faster than it");
  app.add_option("--max-torque", settings.ik.maxJointTorque_Nm, "joint torque limit (2b), N.m")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag("--no-torque-limit", noTorque, "do not enforce the torque limit (2b)");
  app.add_option("--config", configPath,
                 "TOML settings: [pipeline], [ik] (joint ranges, velocity and torque limits) "
                 "and [subject] as in armcapd.toml; the options above win over the file")
      ->check(existingInput());
  app.add_flag("--quiet", quiet, "no progress on stderr, no summary on stdout");
  if (const int code = parseArguments(app, argc, argv); code >= 0) return code;
  if (!configPath.empty()) {
    daemon::ProcessSettings file;
    try {
      daemon::loadProcessConfig(configPath, file);
    } catch (const daemon::ProcessError& e) {
      return fail(e.what());
    }
    auto given = [&](const char* option) { return app.count(option) > 0; };
    daemon::TrajectorySettings merged = file.trajectory;
    if (given("--rate")) merged.signal.resample = settings.signal.resample;
    if (given("--max-gap")) merged.signal.gapFill = settings.signal.gapFill;
    if (given("--cutoff")) merged.signal.lowPass.cutoff_Hz = settings.signal.lowPass.cutoff_Hz;
    if (given("--filter-order")) merged.signal.lowPass.order = settings.signal.lowPass.order;
    if (given("--max-torque")) merged.ik.maxJointTorque_Nm = settings.ik.maxJointTorque_Nm;
    if (!given("--max-velocity"))
      maxVelocity_degps = algo::rad2deg(merged.ik.maxJointVelocity_radps);
    if (!given("--strict-velocity")) noRaise = !merged.ik.raiseVelocityLimitWhenExceeded;
    if (!given("--no-torque-limit")) noTorque = !merged.ik.enforceTorqueLimit;
    settings = merged;
    const daemon::SubjectOverrides& subject = file.subject;  // 0 lengths: estimate
    if (!given("--side") && subject.side)
      side = *subject.side == algo::Side::Left ? "left" : "right";
    if (!given("--upper-arm-length") && subject.upperArm_m && *subject.upperArm_m > 0)
      upperArm_m = *subject.upperArm_m;
    if (!given("--forearm-length") && subject.forearm_m && *subject.forearm_m > 0)
      forearm_m = *subject.forearm_m;
    if (!given("--height") && subject.height_m) height_m = *subject.height_m;
    if (!given("--mass") && subject.mass_kg) mass_kg = *subject.mass_kg;
    if (!given("--sex") && subject.sex) sex = *subject.sex == algo::Sex::Female ? "female" : "male";
  }

  daemon::MarkerTable table;
  try {
    const bool csv = trcPath.size() > 4 && trcPath.compare(trcPath.size() - 4, 4, ".csv") == 0;
    table = csv ? daemon::readViconCsv(trcPath) : daemon::readTrc(trcPath);
  } catch (const std::exception& e) {
    return fail(e.what());
  }
  if (table.frameCount() < 2) return fail(trcPath + ": fewer than 2 frames");

  daemon::TrajectoryInput input;
  input.time_s = table.time_s;
  input.source = trcPath;
  if (table.headerFrameCount != 0 && table.headerFrameCount != table.frameCount()) {
    input.warnings.push_back(trcPath + ": the header says " +
                             std::to_string(table.headerFrameCount) + " frames, the file has " +
                             std::to_string(table.frameCount()) + " rows (the rows are used)");
    std::fprintf(stderr, "warning: %s\n", input.warnings.back().c_str());
  }
  std::string error;
  input.shoulder_m = markerSeries(table, shoulderName, trcPath, error);
  if (error.empty()) input.elbow_m = markerSeries(table, elbowName, trcPath, error);
  if (error.empty()) input.hand_m = markerSeries(table, handName, trcPath, error);
  if (!error.empty()) return fail(error);
  if (!bodyFromLab.empty()) {
    algo::Mat3 r{};
    for (int i = 0; i < 9; ++i) r[i] = bodyFromLab[i];
    if (!isRotation(r))
      return fail("--body-from-lab is not a rotation matrix (orthonormal, det +1)");
    rotate(input.shoulder_m, r);
    rotate(input.elbow_m, r);
    rotate(input.hand_m, r);
  }
  input.subject.side = algo::parseSide(side).value_or(algo::Side::Right);  // --side was checked
  input.subject.upperArm_m = upperArm_m;
  input.subject.forearm_m = forearm_m;
  input.subject.bodyGiven = std::isfinite(height_m) || std::isfinite(mass_kg) || !sex.empty();
  if (std::isfinite(height_m)) input.subject.body.height_m = height_m;
  if (std::isfinite(mass_kg)) input.subject.body.mass_kg = mass_kg;
  if (sex == "female") input.subject.body.sex = algo::Sex::Female;

  settings.signal.filterEnabled = !noFilter;
  settings.ik.maxJointVelocity_radps = algo::deg2rad(maxVelocity_degps);
  settings.ik.raiseVelocityLimitWhenExceeded = !noRaise;
  settings.ik.enforceTorqueLimit = !noTorque;
  if (settings.signal.lowPass.cutoff_Hz >= settings.signal.resample.rate_Hz / 2)
    return fail("--cutoff must be below half the --rate (Nyquist)");

  daemon::TrajectoryResult result;
  {
    Progress progress("ik", quiet);
    try {
      result = daemon::runTrajectoryStage(input, settings, [&](const std::string&, double f) {
        progress.update(100.0 * f, 100.0);
      });
    } catch (const std::invalid_argument& e) {
      return fail(trcPath + ": " + e.what());
    }
    progress.finish();
  }
  try {
    daemon::writeTrajectoryOutputs(result, outDir);
  } catch (const std::exception& e) {
    return fail(e.what());
  }
  const algo::IkReport& k = result.ik.report;
  if (k.status == algo::IkStatus::Failed || k.status == algo::IkStatus::Infeasible ||
      k.status == algo::IkStatus::NotSolved)
    std::fprintf(stderr, "warning: IK status %s (see %s/report.json)\n", algo::toString(k.status),
                 outDir.c_str());
  if (!quiet) {
    std::printf("%zu frames (%.1f Hz measured) -> %zu samples at %.0f Hz, %zu estimated\n",
                result.inputFrames, result.measuredRate_Hz, result.grid.count, result.grid.rate_Hz,
                k.estimatedSamples);
    auto origin = [](algo::LengthSource s) {
      return s == algo::LengthSource::Measured    ? "given"
             : s == algo::LengthSource::Estimated ? "estimated"
                                                  : "fallback default";
    };
    std::printf("lengths l1 %.3f m (%s), l2 %.3f m (%s)\n", result.lengths.lengths.upperArm_m,
                origin(result.lengths.upperArm.source), result.lengths.lengths.forearm_m,
                origin(result.lengths.forearm.source));
    std::printf(
        "IK %s, residual RMS elbow %.1f mm, hand %.1f mm%s\n", algo::toString(k.status),
        1e3 * k.elbowResidualRms_m, 1e3 * k.handResidualRms_m,
        k.velocityLimitRaised ? ", velocity limit raised (movement faster than the limit)" : "");
    std::printf("wrote %s/{angles.csv, angles.mot, markers.trc, report.json}\n", outDir.c_str());
  }
  return 0;
}

}  // namespace armcap::cli
