// armcap simulate: a synthetic recording of the paper's protocol with its exact ground truth.
//
// Writes DIR as a recording (hal/recording.md) from the simulated Kinect (the same
// hal::CameraSim the daemon uses live), plus truth.csv (angles.csv layout, exact angles at
// every frame timestamp), truth_markers.csv (the three markers in the camera frame),
// subject.json with the true segment lengths and truth_mounting.json (the true mounting,
// whether or not camera.json carries it). --calibration-sheet writes a calibration capture
// instead (algo/calibration.md: the empty chair with the sheet on its seat): no arm truth,
// subject.json with the side only, truth_mounting.json with each sheet's true pose.
//
// truth_mounting.json: "side"; "body_from_camera" (R_BC, rows, p_B = R_BC p_C); "tilt_deg",
// "roll_deg", "turn_deg" (R_BC's angles as in sim_protocol_scene.h); "camera_in_body_m";
// "in_camera_json" (false with --hide-mounting); for a calibration capture "sheets", one per
// sheet: its placement ("yaw_deg", "lean_deg", "forward_m", "lateral_m", "flat"), its true
// pose "camera_from_board" (rows) and "board_origin_in_camera_m" (p_C = R p_S + t, OpenCV's
// rvec/tvec sense, board frame S of algo/calibration.md), and "implied_body_from_camera":
// algo/calibration.md's R_BS R_SC, what a perfect estimate of that pose gives (it differs from
// body_from_camera by the placement error).
#include <armcap/daemon/camera_factory.h>
#include <armcap/daemon/formats.h>
#include <armcap/hal/camera_sim.h>
#include <armcap/hal/recording.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_common.h"
#include "commands.h"

namespace armcap::cli {
namespace {

// "elbow:5:9.5" -> marker 1 hidden from 5 s to 9.5 s; false on any malformed part.
bool parseOcclusion(const std::string& text, daemon::SimOcclusion& out) {
  const size_t a = text.find(':');
  const size_t b = a == std::string::npos ? a : text.find(':', a + 1);
  if (b == std::string::npos) return false;
  out.markerId = daemon::markerIdFromName(text.substr(0, a));
  try {
    size_t used = 0;
    const std::string start = text.substr(a + 1, b - a - 1), end = text.substr(b + 1);
    out.start_s = std::stod(start, &used);
    if (used != start.size()) return false;
    out.end_s = std::stod(end, &used);
    if (used != end.size()) return false;
  } catch (const std::exception&) {
    return false;
  }
  return out.markerId >= 0 && std::isfinite(out.start_s) && std::isfinite(out.end_s) &&
         out.end_s > out.start_s;
}

void writeMarkerRow(std::ostream& out, double time_s, const daemon::SimTruth& t) {
  char line[256];
  std::snprintf(line, sizeof line, "%.6f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f\n", time_s,
                t.shoulder.x, t.shoulder.y, t.shoulder.z, t.elbow.x, t.elbow.y, t.elbow.z, t.hand.x,
                t.hand.y, t.hand.z);
  out << line;
}

nlohmann::ordered_json matrixJson(const algo::Mat3& m) {
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({m[3 * r], m[3 * r + 1], m[3 * r + 2]});
  return rows;
}

algo::Mat3 product(const algo::Mat3& a, const algo::Mat3& b) {
  algo::Mat3 c{};
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < 3; ++j) c[3 * r + j] += a[3 * r + k] * b[3 * k + j];
  return c;
}

// truth_mounting.json (the file comment above).
std::string mountingTruthJson(const daemon::ProtocolScene& scene, bool inCameraJson) {
  const daemon::ProtocolSceneSettings& s = scene.settings();
  const bool right = s.side == algo::Side::Right;
  nlohmann::ordered_json doc;
  doc["side"] = algo::sideName(s.side);
  doc["body_from_camera"] = matrixJson(scene.rotationBodyFromCamera());
  doc["tilt_deg"] = s.mounting.tilt_deg;
  doc["roll_deg"] = s.mounting.roll_deg;
  doc["turn_deg"] = s.mounting.turn_deg;
  const algo::Vec3& c = scene.cameraCentreInBody();
  doc["camera_in_body_m"] = {c.x, c.y, c.z};
  doc["in_camera_json"] = inCameraJson;
  if (scene.isCalibrationCapture()) {
    // algo/calibration.md: R_BC = R_BS R_SC with the spec's R_BS for an upright, square sheet.
    const algo::Mat3 bodyFromBoard = right ? algo::Mat3{1, 0, 0, 0, -1, 0, 0, 0, -1}
                                           : algo::Mat3{-1, 0, 0, 0, -1, 0, 0, 0, 1};
    nlohmann::ordered_json sheets = nlohmann::ordered_json::array();
    for (const daemon::SimSheetTruth& t : scene.sheets()) {
      const algo::Mat3& r = t.cameraFromBoard;
      const algo::Mat3 boardFromCamera{r[0], r[3], r[6], r[1], r[4], r[7], r[2], r[5], r[8]};
      nlohmann::ordered_json sheet;
      sheet["yaw_deg"] = t.placement.yaw_deg;
      sheet["lean_deg"] = t.placement.lean_deg;
      sheet["forward_m"] = t.placement.forward_m;
      sheet["lateral_m"] = t.placement.lateral_m;
      sheet["flat"] = t.placement.flat;
      sheet["camera_from_board"] = matrixJson(t.cameraFromBoard);
      sheet["board_origin_in_camera_m"] = {t.boardOrigin.x, t.boardOrigin.y, t.boardOrigin.z};
      sheet["implied_body_from_camera"] = matrixJson(product(bodyFromBoard, boardFromCamera));
      sheets.push_back(sheet);
    }
    doc["sheets"] = sheets;
  }
  return doc.dump(2) + "\n";
}

}  // namespace

int runSimulate(int argc, char** argv) {
  CLI::App app{
      "Write a synthetic Kinect recording of the paper's protocol (Fig. 3) with its "
      "exact ground truth: truth.csv, truth_markers.csv, subject.json, truth_mounting.json; "
      "or, with --calibration-sheet, a calibration capture (algo/calibration.md).",
      "armcap simulate"};
  std::string out;
  daemon::SimCameraSettings sim;
  std::string side = "right";
  std::vector<std::string> occlusions;
  bool ideal = false, quiet = false, hideMounting = false, calibrationSheet = false;
  daemon::SimSheetPlacement sheet;
  int sheetCount = 1;
  bool cushion = false, walker = false;
  bool noDepthNoise = false, noQuantisation = false, noShadows = false, noEdgeDropout = false,
       noInkDropout = false, noColourNoise = false, noMotionBlur = false, noExposureDrift = false,
       noTimingJitter = false;
  app.add_option("--out", out, "recording directory to create")->required();
  app.add_option("--subject", sim.subject, "simulated subject (reproducible anthropometry)")
      ->check(CLI::PositiveNumber);
  app.add_option("--trial", sim.trial, "trial number (varies timing and targets)")
      ->check(CLI::PositiveNumber);
  app.add_option("--seed", sim.seed, "noise, timing and target variation");
  app.add_option("--side", side, "moving arm")->check(sideNameCheck());
  app.add_option("--duration", sim.duration_s,
                 "seconds to record (default: one protocol pass; longer repeats it)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--occlude", occlusions,
                 "hide a marker over a span, MARKER:T0:T1 (shoulder|elbow|hand, seconds)");
  app.add_option("--peak-velocity", sim.peakVelocity_degps,
                 "perform the protocol fast: every move peaks at 85-100 % of this joint "
                 "velocity, deg/s (default: the paper's pace, under 90)")
      ->check(CLI::Range(10.0, 2000.0));
  double exposure_ms = -1;
  app.add_option("--exposure", exposure_ms,
                 "colour exposure the motion blur integrates over, ms (default 12)")
      ->check(CLI::Range(0.0, 33.0));
  app.add_option("--tilt", sim.mounting.tilt_deg, "camera tilt above horizontal, degrees")
      ->check(CLI::Range(-27.0, 27.0));
  app.add_option("--distance", sim.mounting.distance_m, "camera to shoulder marker, metres")
      ->check(CLI::Range(0.6, 5.0));
  app.add_option("--height", sim.mounting.height_m,
                 "camera above the shoulder marker, metres (< 0: below; default: where the "
                 "install guide puts it for the tilt, the whole reach in view)")
      ->check(CLI::Range(-1.5, 1.5));
  app.add_option("--turn", sim.mounting.turn_deg,
                 "camera turned about the vertical, degrees (> 0: towards where the subject "
                 "faces)")
      ->check(CLI::Range(-30.0, 30.0));
  app.add_option("--roll", sim.mounting.roll_deg,
                 "camera rolled about its optical axis, degrees (> 0: its side towards where "
                 "the subject faces lowered)")
      ->check(CLI::Range(-15.0, 15.0));
  app.add_flag("--hide-mounting", hideMounting,
               "leave body_from_camera out of camera.json, as a live camera's recording "
               "(truth_mounting.json keeps it)");
  app.add_flag("--calibration-sheet", calibrationSheet,
               "a calibration capture: the empty chair with the calibration sheet on its seat "
               "(default duration 3 s)");
  app.add_option("--sheet-yaw", sheet.yaw_deg,
                 "sheet turned about the vertical, degrees (> 0: face towards where the subject "
                 "faces)")
      ->check(CLI::Range(-30.0, 30.0));
  app.add_option("--sheet-lean", sheet.lean_deg,
                 "sheet leaning about its bottom edge, degrees (> 0: top away from the camera)")
      ->check(CLI::Range(-15.0, 15.0));
  app.add_option("--sheet-forward", sheet.forward_m, "sheet ahead of the hip, metres")
      ->check(CLI::Range(-0.15, 0.15));
  app.add_option("--sheet-lateral", sheet.lateral_m,
                 "sheet towards the camera from the middle of the seat, metres")
      ->check(CLI::Range(-0.15, 0.15));
  app.add_option("--sheet-count", sheetCount,
                 "sheets on the seat: 0 (none), 1, 2 (the second 0.23 m further forward, "
                 "turned 10 degrees)")
      ->check(CLI::Range(0, 2));
  app.add_flag("--sheet-flat", sheet.flat, "the sheet lies flat on the seat, face up");
  app.add_flag("--sheet-cushion", cushion,
               "a cushion on the seat in front of the sheet hides its bottom row");
  app.add_flag("--walk-through", walker,
               "a person walks between the camera and the chair in the middle of the capture");
  app.add_flag("--ideal", ideal, "turn every sensor flaw off (exact depth, clean colour, 30 Hz)");
  app.add_flag("--no-depth-noise", noDepthNoise, "no disparity noise");
  app.add_flag("--no-quantisation", noQuantisation, "no 1/8 px disparity quantisation");
  app.add_flag("--no-shadows", noShadows, "no projector shadows");
  app.add_flag("--no-edge-dropout", noEdgeDropout, "no holes along depth edges");
  app.add_flag("--no-ink-dropout", noInkDropout, "black ink always returns depth");
  app.add_flag("--no-colour-noise", noColourNoise, "no colour noise");
  app.add_flag("--no-motion-blur", noMotionBlur, "no motion blur");
  app.add_flag("--no-exposure-drift", noExposureDrift, "constant exposure");
  app.add_flag("--no-timing-jitter", noTimingJitter, "exact 30 Hz, no dropped frames");
  app.add_flag("--quiet", quiet, "no progress on stderr, no summary on stdout");
  if (const int code = parseArguments(app, argc, argv); code >= 0) return code;

  sim.side = algo::parseSide(side).value_or(algo::Side::Right);  // sideNameCheck() checked it
  sim.publishMounting = !hideMounting;
  for (const char* option : {"--sheet-yaw", "--sheet-lean", "--sheet-forward", "--sheet-lateral",
                             "--sheet-count", "--sheet-flat", "--sheet-cushion", "--walk-through"})
    if (!calibrationSheet && app.count(option) > 0)
      return fail(std::string(option) + " needs --calibration-sheet");
  if (calibrationSheet && !occlusions.empty())
    return fail("--occlude hides arm markers: a calibration capture has none");
  if (calibrationSheet) {
    sim.calibration.sheets.clear();
    for (int i = 0; i < sheetCount; ++i) {
      daemon::SimSheetPlacement placement = sheet;
      if (i == 1) placement.yaw_deg += sheet.yaw_deg <= 0 ? 10 : -10;
      sim.calibration.sheets.push_back(placement);
    }
    sim.calibration.cushion = cushion;
    sim.calibration.walker = walker;
    sim.calibration.duration_s = sim.duration_s > 0 ? sim.duration_s : 3.0;
  }
  for (const std::string& text : occlusions) {
    daemon::SimOcclusion o;
    if (!parseOcclusion(text, o))
      return fail("--occlude '" + text +
                  "': expected MARKER:T0:T1 with MARKER shoulder, elbow "
                  "or hand and T1 > T0 seconds");
    sim.occlusions.push_back(o);
  }
  hal::SimEffects& e = sim.effects;
  if (ideal) e = hal::SimEffects::ideal();
  if (noDepthNoise) e.depthNoise = false;
  if (noQuantisation) e.depthQuantisation = false;
  if (noShadows) e.projectorShadows = false;
  if (noEdgeDropout) {
    e.edgeDropout = false;
    e.randomDropout = 0;
  }
  if (noInkDropout) e.inkDropout = false;
  if (noColourNoise) e.colourNoise = false;
  if (noMotionBlur) e.motionBlur = false;
  if (exposure_ms >= 0) e.exposure_s = exposure_ms / 1000;
  if (noExposureDrift) e.exposureDrift = false;
  if (noTimingJitter) e.irregularTiming = false;

  std::shared_ptr<daemon::ProtocolScene> scene;
  try {
    scene = calibrationSheet ? daemon::makeCalibrationScene(sim) : daemon::makeProtocolScene(sim);
  } catch (const std::invalid_argument& error) {
    return fail(error.what());
  }
  const double duration_s = sim.duration_s > 0 ? sim.duration_s : scene->duration_s();
  hal::CameraSimSettings cameraSettings;
  cameraSettings.scene = scene;
  cameraSettings.effects = e;
  cameraSettings.seed = sim.seed;
  cameraSettings.duration_s = duration_s;
  cameraSettings.loop = duration_s > scene->duration_s();
  hal::CameraSim camera(cameraSettings);
  if (hal::Status s = camera.open(); !s) return fail(s.message());
  if (hal::Status s = camera.start(); !s) return fail(s.message());

  hal::RecordingWriter writer;
  if (hal::Status s = writer.open(out, camera.info()); !s) return fail(s.message());
  const algo::SubjectBody& body = scene->subject();
  hal::SubjectInfo subject;
  subject.side = side;  // a calibration capture: which side the sheet's arrow was set up for
  if (!calibrationSheet) {
    subject.upperArmLength_m = body.arm.upperArm_m;
    subject.forearmLength_m = body.arm.forearm_m;
    subject.height_m = body.height_m;
    subject.mass_kg = body.mass_kg;
  }
  if (hal::Status s = writer.writeSubject(subject); !s) return fail(s.message());
  const std::string mountingPath = out + "/truth_mounting.json";
  {
    std::ofstream mounting(mountingPath);
    mounting << mountingTruthJson(*scene, !hideMounting);
    if (!mounting) return fail("cannot write " + mountingPath);
  }

  const std::string markersPath = out + "/truth_markers.csv";
  std::ofstream markers;
  if (!calibrationSheet) {
    markers.open(markersPath);
    if (!markers) return fail("cannot write " + markersPath);
    markers << "time_s,shoulder_x_m,shoulder_y_m,shoulder_z_m,elbow_x_m,elbow_y_m,elbow_z_m,"
               "hand_x_m,hand_y_m,hand_z_m\n";
  }
  daemon::AngleTable truth;
  Progress progress("simulate", quiet);
  hal::Frame frame;
  size_t frames = 0;
  double firstTime_s = 0, lastTime_s = 0;
  const auto started = std::chrono::steady_clock::now();
  for (;;) {
    const hal::ReadStatus status = camera.read(frame, 1000);
    if (status == hal::ReadStatus::EndOfStream) break;
    if (status != hal::ReadStatus::Frame)
      return fail("simulated camera: " + camera.lastError().message());
    if (hal::Status s = writer.write(frame); !s) return fail(s.message());
    if (frames++ == 0) firstTime_s = frame.deviceTime_s;
    lastTime_s = frame.deviceTime_s;
    progress.update(frame.deviceTime_s, duration_s);
    if (calibrationSheet) continue;
    const daemon::SimTruth t = scene->truthAt(camera.lastSceneTime_s());
    truth.time_s.push_back(frame.deviceTime_s);
    truth.angles_deg.push_back({algo::rad2deg(t.theta[0]), algo::rad2deg(t.theta[1]),
                                algo::rad2deg(t.theta[2]), algo::rad2deg(t.theta[3])});
    writeMarkerRow(markers, frame.deviceTime_s, t);
  }
  progress.finish();
  if (hal::Status s = writer.close(); !s) return fail(s.message());
  if (!calibrationSheet) {
    markers.close();
    if (!markers) return fail("cannot write " + markersPath);
    try {
      daemon::writeAnglesCsv(out + "/truth.csv", truth);
    } catch (const std::exception& error) {
      return fail(error.what());
    }
  }
  if (quiet) return 0;
  const double elapsed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  const size_t n = frames;
  const double span_s = n > 1 ? lastTime_s - firstTime_s : 0;
  std::printf("wrote %zu frames over %.2f s (%.1f Hz mean) to %s in %.1f s (%.1f ms a frame)\n", n,
              span_s, n > 1 ? (n - 1) / span_s : 0.0, out.c_str(), elapsed_s,
              n ? 1000 * elapsed_s / n : 0.0);
  if (calibrationSheet) {
    std::printf("calibration capture: %zu sheet(s)%s%s, camera tilt %g, turn %g, roll %g deg%s\n",
                scene->sheets().size(), cushion ? ", cushion" : "",
                walker ? ", a person walking through" : "", sim.mounting.tilt_deg,
                sim.mounting.turn_deg, sim.mounting.roll_deg,
                hideMounting ? " (not in camera.json)" : "");
    return 0;
  }
  std::printf("subject %d: %.3f m, %.1f kg, %s arm, l1 %.4f m, l2 %.4f m; trial %d, seed %llu\n",
              body.number, body.height_m, body.mass_kg, side.c_str(), body.arm.upperArm_m,
              body.arm.forearm_m, sim.trial, static_cast<unsigned long long>(sim.seed));
  return 0;
}

}  // namespace armcap::cli
