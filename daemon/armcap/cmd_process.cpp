// armcap process: the paper's whole offline pipeline on a recording (daemon/armcap/cli.md).
#include <armcap/daemon/process_pipeline.h>
#include <armcap/daemon/settings.h>

#include <CLI/CLI.hpp>

#include <cstdio>
#include <optional>
#include <string>

#include "cli_common.h"
#include "commands.h"

namespace armcap::cli {

int runProcess(int argc, char** argv) {
  CLI::App app{
      "Runs the whole offline pipeline on a recording (hal/recording.md): marker detection "
      "and tracking, depth lifting, resampling to 30 Hz, gap filling, zero-phase low-pass "
      "filtering and constrained IK. Writes markers.trc, angles.csv, angles.mot and "
      "report.json into --out. The subject comes, key by key, from the flags, else the "
      "recording's subject.json, else --config's [subject], else the defaults (report.json "
      "\"subject_source\" says which).",
      argv[0]};
  std::string input, outDir, configPath, side, sex, cameraJson, mountingPath;
  std::optional<double> upperArm_m, forearm_m, height_m, mass_kg;
  std::string depthSampling;
  bool quiet = false;
  app.add_option("INPUT", input,
                 "recording directory (rgb.txt, depth.txt, camera.json) or OpenNI2 .oni file")
      ->required()
      ->check(existingInput());
  app.add_option("--out", outDir, "output directory (created if needed)")->required();
  app.add_option("--side", side, "arm that moves (overrides subject.json)")->check(sideNameCheck());
  app.add_option("--upper-arm-length", upperArm_m, "shoulder to elbow marker, m (l1)")
      ->check(CLI::Range(0.1, 0.6));
  app.add_option("--forearm-length", forearm_m, "elbow to hand marker, m (l2)")
      ->check(CLI::Range(0.1, 0.7));
  app.add_option("--height", height_m, "subject height, m (torque limit)")
      ->check(CLI::Range(0.5, 2.5));
  app.add_option("--mass", mass_kg, "subject mass, kg (torque limit)")
      ->check(CLI::Range(10.0, 300.0));
  app.add_option("--sex", sex, "anthropometric tables")->check(CLI::IsMember({"male", "female"}));
  app.add_option("--config", configPath,
                 "TOML settings: [pipeline] [markers] [tracker] [depth], and [subject] for what "
                 "the recording's subject.json does not say (armcapd.toml works as is)")
      ->check(existingInput());
  app.add_option("--depth-sampling", depthSampling,
                 "marker depth: plane (robust plane over the quad), median, or paper (centre "
                 "pixel, 3x3 mean when missing)")
      ->check(CLI::IsMember({"plane", "median", "paper"}));
  app.add_option("--camera-json", cameraJson,
                 "for an .oni input: camera.json (hal/recording.md) with the intrinsics and "
                 "body_from_camera the .oni cannot carry")
      ->check(existingInput());
  app.add_option("--mounting", mountingPath,
                 "mounting file of `armcap calibrate`, for a recording whose camera.json has no "
                 "body_from_camera (camera.json's stays the first choice)")
      ->check(existingInput());
  app.add_flag("--quiet", quiet, "no progress on stderr, no summary on stdout");
  if (const int code = parseArguments(app, argc, argv); code >= 0) return code;

  daemon::ProcessSettings settings;
  try {
    if (!configPath.empty()) daemon::loadProcessConfig(configPath, settings);
    // Flags win over subject.json, which wins over the config's [subject] (processRecording).
    daemon::SubjectOverrides& flags = settings.subjectFlags;
    if (!side.empty()) flags.side = algo::parseSide(side);  // sideNameCheck() checked it
    flags.upperArm_m = upperArm_m;
    flags.forearm_m = forearm_m;
    flags.height_m = height_m;
    flags.mass_kg = mass_kg;
    if (!sex.empty()) flags.sex = sex == "male" ? algo::Sex::Male : algo::Sex::Female;
    if (!depthSampling.empty())
      settings.markers.depth.sampling = algo::depthSamplingFromString(depthSampling.c_str());
    settings.cameraJsonPath = cameraJson;
    settings.mountingPath = mountingPath;

    // One progress line per stage (tracking, then the trajectory stage's steps).
    std::optional<Progress> progress;
    std::string currentStage;
    const daemon::ProcessResult result = daemon::processRecording(
        input, outDir, settings, [&](const std::string& stage, double fraction) {
          if (!progress || stage != currentStage) {
            currentStage = stage;
            progress.reset();
            progress.emplace("process: " + stage, quiet);
          }
          progress->update(100 * fraction, 100);
        });
    progress.reset();
    // The summary is a result, so stdout (as ik and simulate do): stderr carries only
    // progress, on a terminal, and errors (daemon/armcap/cli.md).
    if (!quiet) {
      const daemon::MarkerStageSummary& m = result.markers;
      std::printf("%zu frames at %.1f Hz; ", m.frames, m.measuredRate_Hz());
      for (int i = 0; i < algo::kMarkerCount; ++i) {
        const double n = m.frames > 0 ? double(m.frames) : 1.0;
        std::printf("%s %.0f%% found", algo::kMarkerNames[i],
                    100 * (m.markers[i].detected + m.markers[i].tracked) / n);
        // A marker that leaves the image: the camera does not see the whole reach.
        if (m.markers[i].outOfView > 0)
          std::printf(" (%.0f%% out of view)", 100 * m.markers[i].outOfView / n);
        if (i + 1 < algo::kMarkerCount) std::printf(", ");
      }
      std::printf("; mounting: %s", m.mounting.source.c_str());
      const std::optional<daemon::GravityMeasurement>& gravity = result.markerSettings.gravity;
      if (gravity && m.mounting.kind == daemon::MountingKind::Gravity) {
        const algo::GravityEstimate& g = gravity->estimate;
        std::printf(" (tilt %.1f +- %.1f deg", g.tilt_deg, g.tiltUncertainty_deg);
        if (g.rollMeasured())
          std::printf(", roll %.1f +- %.1f deg)", g.roll_deg, g.rollUncertainty_deg);
        else
          std::printf(", roll not measured)");
      } else if (!m.mounting.calibrated()) {
        std::printf(" (%s)", m.mounting.status().c_str());
      }
      std::printf("; %.1f s (tracking %.2f ms/frame); wrote %s\n", result.timings.total_s,
                  m.frames ? 1e3 * m.trackingTime_s / m.frames : 0.0, outDir.c_str());
    }
  } catch (const daemon::ProcessError& e) {
    return fail(e.what());
  } catch (const std::invalid_argument& e) {
    return fail(e.what());
  } catch (const std::exception& e) {
    return fail(std::string("process: ") + e.what());
  }
  return 0;
}

}  // namespace armcap::cli
