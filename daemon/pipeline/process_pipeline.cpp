// processRecording: replay -> MarkerPipeline -> trajectory stage -> files, and the tracking
// section of report.json.
#include <armcap/daemon/process_pipeline.h>

#include <armcap/daemon/camera_factory.h>
#include <armcap/hal/camera_replay.h>
#include <armcap/hal/recording.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace armcap::daemon {

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// What an .oni cannot carry, from a camera.json (hal/recording.md) the user gives: the
// intrinsics the stream was taken with (OpenNI2 only knows the lens angle and derives
// fx/fy from it) and the installation rotation. Width and height must be the stream's;
// depth stays in the stream's own units (depth_factor of the file is not used).
hal::CameraInfo withCameraJson(hal::CameraInfo info, const std::string& path) {
  const hal::Result<hal::CameraInfo> file = hal::readCameraJson(path);
  if (!file) throw ProcessError(file.status().message());
  const hal::Intrinsics& given = file.value().intrinsics;
  if (given.width != info.intrinsics.width || given.height != info.intrinsics.height)
    throw ProcessError(path + ": " + std::to_string(given.width) + "x" +
                       std::to_string(given.height) + " does not match the recording's " +
                       std::to_string(info.intrinsics.width) + "x" +
                       std::to_string(info.intrinsics.height) + " frames");
  info.intrinsics = given;
  if (file.value().bodyFromCamera) info.bodyFromCamera = file.value().bodyFromCamera;
  return info;
}

// subject.json of the recording as one layer of subject values (its strings checked).
SubjectOverrides subjectFileLayer(const hal::SubjectInfo& file, const std::string& where) {
  SubjectOverrides layer;
  if (file.side) {
    layer.side = algo::parseSide(*file.side);
    if (!layer.side)
      throw ProcessError(where + ": side must be \"left\" or \"right\", got \"" + *file.side +
                         "\"");
  }
  layer.upperArm_m = file.upperArmLength_m;
  layer.forearm_m = file.forearmLength_m;
  layer.height_m = file.height_m;
  layer.mass_kg = file.mass_kg;
  if (file.sex) {
    if (*file.sex == "male")
      layer.sex = algo::Sex::Male;
    else if (*file.sex == "female")
      layer.sex = algo::Sex::Female;
    else
      throw ProcessError(where + ": sex must be \"male\" or \"female\", got \"" + *file.sex + "\"");
  }
  return layer;
}

// Puts every value the layer gives over what subject holds, noting its source. A length of
// 0 (config files) means "estimate from the data".
void applySubjectLayer(const SubjectOverrides& layer, const std::string& source,
                       algo::Subject& subject, SubjectSources& sources) {
  if (layer.side) {
    subject.side = *layer.side;
    sources.side = source;
  }
  if (layer.upperArm_m) {
    subject.upperArm_m = *layer.upperArm_m != 0 ? *layer.upperArm_m : algo::kNaN;
    sources.upperArm = source;
  }
  if (layer.forearm_m) {
    subject.forearm_m = *layer.forearm_m != 0 ? *layer.forearm_m : algo::kNaN;
    sources.forearm = source;
  }
  if (layer.height_m) {
    subject.body.height_m = *layer.height_m;
    sources.height = source;
  }
  if (layer.mass_kg) {
    subject.body.mass_kg = *layer.mass_kg;
    sources.mass = source;
  }
  if (layer.sex) {
    subject.body.sex = *layer.sex;
    sources.sex = source;
  }
  if (layer.height_m || layer.mass_kg || layer.sex) subject.bodyGiven = true;
}

// The subject of a run, per key from the first source that gives it: the command line, the
// recording's subject.json, the config file's [subject], the built-in defaults
// (hal/recording.md: "command-line flags override it"; a clinic's config must not turn a
// left-arm recording into a right arm).
algo::Subject resolveSubject(const std::optional<hal::SubjectInfo>& file,
                             const ProcessSettings& settings, const std::string& directory,
                             SubjectSources& sources) {
  algo::Subject subject;
  sources = SubjectSources{};
  applySubjectLayer(settings.subject, "config", subject, sources);
  if (file)
    applySubjectLayer(subjectFileLayer(*file, directory + "/subject.json"), "subject.json", subject,
                      sources);
  applySubjectLayer(settings.subjectFlags, "command line", subject, sources);
  auto check = [](double value, double lo, double hi, const char* what) {
    if (std::isnan(value)) return;
    if (!(value >= lo && value <= hi)) {
      std::ostringstream message;
      message << what << " " << value << " is outside " << lo << ".." << hi;
      throw ProcessError(message.str());
    }
  };
  check(subject.upperArm_m, 0.1, 0.6, "upper-arm length (m)");
  check(subject.forearm_m, 0.1, 0.7, "forearm length (m)");
  check(subject.body.height_m, 0.5, 2.5, "height (m)");
  check(subject.body.mass_kg, 10, 300, "mass (kg)");
  return subject;
}

nlohmann::json settingsJson(const MarkerPipelineSettings& s) {
  const algo::TrackerParams& t = s.tracker;
  return {{"dictionary", t.markers.dictionary.name},
          {"ids",
           {{"shoulder", t.markers.shoulderId},
            {"elbow", t.markers.elbowId},
            {"hand", t.markers.handId}}},
          {"marker_size_m", t.markers.markerSize_m},
          {"reanchor_every_frames", t.reanchorEvery_frames},
          {"roi_upsample", t.roiUpsample},
          {"roi_margin_sides", t.roiMargin_sides},
          {"full_frame_search_every_frames", t.fullFrameSearchEvery_frames},
          {"klt_max_features", t.maxFeatures},
          {"klt_min_tracked_points", t.minTrackedPoints},
          {"klt_forward_backward_max_px", t.forwardBackwardMax_px},
          {"depth_sampling", algo::toString(s.depth.sampling)},
          {"depth_quad_scale", s.depth.quadScale},
          {"depth_outlier_threshold_m", s.depth.outlierThreshold_m}};
}

// report.json "mounting" of a gravity measurement: what was found, how sure, from which planes.
nlohmann::json gravityReport(const GravityMeasurement& gravity, bool used) {
  const algo::GravityEstimate& e = gravity.estimate;
  nlohmann::json surfaces = nlohmann::json::array();
  int refused = 0;
  for (const algo::GravitySurface& s : e.surfaces) {
    if (!s.used) {
      ++refused;
      continue;
    }
    surfaces.push_back({{"kind", algo::toString(s.kind)},
                        {"normal", {s.normal.x, s.normal.y, s.normal.z}},
                        {"centroid_m", {s.centroid_m.x, s.centroid_m.y, s.centroid_m.z}},
                        {"area_m2", s.area_m2},
                        {"inliers", s.inliers},
                        {"images", s.images},
                        {"sigma_deg", s.sigma_deg},
                        {"residual_deg", s.residual_deg}});
  }
  auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  return {{"source", gravity.source},
          {"status", algo::toString(e.status)},
          {"used", used},
          {"down", {e.down.x, e.down.y, e.down.z}},
          {"tilt_deg", e.tilt_deg},
          {"roll_deg", e.roll_deg},
          {"tilt_uncertainty_deg", e.tiltUncertainty_deg},
          {"roll_uncertainty_deg", e.rollUncertainty_deg},
          {"uncertainty_deg", e.uncertainty_deg},
          {"consistency", number(e.consistency)},
          {"images", e.imagesUsed},
          {"reason", e.reason},
          {"planes_used", surfaces},
          {"planes_refused", refused}};
}

// report.json "mounting": whether the angles rest on a measured mounting, and how good it is.
nlohmann::json mountingReport(const MarkerStageSummary& m, const MarkerPipelineSettings& settings) {
  const MountingChoice& c = m.mounting;
  nlohmann::json j = {{"calibrated", c.calibrated()},
                      {"kind", mountingKindName(c.kind)},
                      {"status", c.status()},
                      {"source", c.source}};
  if (c.kind == MountingKind::Calibration && settings.mounting) {
    const algo::MountingEstimate& e = settings.mounting->estimate;
    j["measured_at"] = settings.mounting->measuredAt;
    j["tilt_deg"] = e.angles.tilt_deg;
    j["roll_deg"] = e.angles.roll_deg;
    j["yaw_deg"] = e.angles.yaw_deg;
    j["frames_used"] = e.framesUsed;
    j["spread_deg"] = e.spread_deg;
  }
  if (settings.gravity) {
    const bool used = c.kind == MountingKind::Gravity;
    if (used) {
      const algo::GravityEstimate& g = settings.gravity->estimate;
      j["tilt_deg"] = g.tilt_deg;
      j["roll_deg"] = g.roll_deg;
      j["yaw_deg"] = 0.0;  // the default mounting's: gravity says nothing about it
      j["tilt_uncertainty_deg"] = g.tiltUncertainty_deg;
      j["roll_uncertainty_deg"] = g.rollUncertainty_deg;
    }
    j["gravity"] = gravityReport(*settings.gravity, used);
  }
  return j;
}

// The input, open: an armcap recording (replay set) or an .oni file (replay null).
struct OpenInput {
  std::unique_ptr<hal::Camera> camera;
  hal::CameraReplay* replay = nullptr;
  hal::CameraInfo info;  ///< the camera's, or the --camera-json file's for an .oni
};

// Step 1: the recording, played back as fast as possible (deterministic, every frame).
OpenInput openInput(const std::string& recordingDir, const ProcessSettings& settings) {
  OpenInput input;
  hal::ReplayOptions replayOptions;
  replayOptions.directory = recordingDir;
  replayOptions.realTime = false;
  replayOptions.maxPairGap_s = settings.maxPairGap_s;
  // A directory is an armcap recording (hal/recording.md); an .oni file is OpenNI2's, played
  // by the openni2 backend through the camera factory (no subject.json, no frame count).
  if (isOniPath(recordingDir)) {
    CameraSettings cameraSettings;
    cameraSettings.backend = "replay";
    cameraSettings.realtime = false;
    cameraSettings.replay.path = recordingDir;
    hal::Result<std::unique_ptr<hal::Camera>> made = makeCamera(cameraSettings);
    if (!made) throw ProcessError(made.status().message());
    input.camera = std::move(made.value());
  } else {
    auto directory = std::make_unique<hal::CameraReplay>(replayOptions);
    input.replay = directory.get();
    input.camera = std::move(directory);
  }
  if (const hal::Status s = input.camera->open(); !s) throw ProcessError(s.message());
  input.info = input.camera->info();
  if (!settings.cameraJsonPath.empty()) {
    if (input.replay)
      throw ProcessError("--camera-json is for .oni inputs: " + recordingDir +
                         " has its own camera.json");
    input.info = withCameraJson(input.info, settings.cameraJsonPath);
  }
  return input;
}

// The gravity of the recording's first seconds, on its own pass over the recording (the
// main pass starts afresh): kGravityFrames frames kGravitySpan_s / (kGravityFrames - 1) apart.
GravityMeasurement measureRecordingGravity(const std::string& recordingDir,
                                           const ProcessSettings& settings) {
  const OpenInput probe = openInput(recordingDir, settings);
  if (const hal::Status s = probe.camera->start(); !s) throw ProcessError(s.message());
  std::vector<hal::Frame> frames;
  constexpr double step_s = kGravitySpan_s / (kGravityFrames - 1);
  double first_s = 0;
  for (int slot = 0, timeouts = 0; slot < kGravityFrames;) {
    hal::Frame frame;
    const hal::ReadStatus status = probe.camera->read(frame, 1000);
    if (status == hal::ReadStatus::Timeout && ++timeouts <= 10) continue;
    if (status != hal::ReadStatus::Frame) break;  // the main pass reports what went wrong
    if (frame.number == 0) first_s = frame.deviceTime_s;
    if (frame.deviceTime_s < first_s + slot * step_s) continue;
    ++slot;
    frames.push_back(std::move(frame));
    if (probe.replay && slot < kGravityFrames)
      if (const hal::Status s = probe.replay->seek(first_s + slot * step_s); !s) break;
  }
  probe.camera->close();
  return measureGravity(frames, probe.info,
                        "the first " + std::to_string(static_cast<int>(kGravitySpan_s)) + " s");
}

// The marker stage's settings for this run: the subject's arm and, from a --mounting file,
// the body_from_camera of a usable calibration.
MarkerPipelineSettings markerSettingsFor(const ProcessSettings& settings, algo::Side side) {
  MarkerPipelineSettings markerSettings = settings.markers;
  markerSettings.side = side;
  if (!settings.mountingPath.empty()) {
    try {
      markerSettings.mounting = readMountingFile(settings.mountingPath);
    } catch (const std::runtime_error& e) {
      throw ProcessError(e.what());
    }
    if (!markerSettings.mounting->usable())
      throw ProcessError(settings.mountingPath + ": the calibration's verdict is \"" +
                         algo::toString(markerSettings.mounting->estimate.verdict) + "\" (" +
                         markerSettings.mounting->estimate.reason + "): calibrate again");
    markerSettings.mountingSource = "mounting file " + settings.mountingPath;
  }
  return markerSettings;
}

// Step 2: detection-tracking and depth lifting, frame by frame, into input's markers; the
// time spent reading and decoding frames is added to decode_s.
void trackMarkers(hal::Camera& camera, MarkerPipeline& markers, std::size_t frameCount,
                  const std::string& recordingDir, const ProcessProgress& progress,
                  TrajectoryInput& input, double& decode_s) {
  int timeouts = 0;
  for (std::size_t k = 0;; ++k) {
    hal::Frame frame;
    const auto readStart = Clock::now();
    const hal::ReadStatus status = camera.read(frame, 1000);
    decode_s += secondsSince(readStart);
    if (status == hal::ReadStatus::EndOfStream) break;
    if (status == hal::ReadStatus::Timeout) {
      // Files never time out for long; a stalled source is an error, not an endless loop.
      if (++timeouts > 10) throw ProcessError(recordingDir + ": no frame for 10 s");
      continue;
    }
    timeouts = 0;
    if (status != hal::ReadStatus::Frame) {
      const hal::Status error = camera.lastError();
      throw ProcessError(error.message().empty() ? recordingDir + ": replay failed"
                                                 : error.message());
    }
    const MarkerSample sample = markers.process(frame);
    input.time_s.push_back(sample.time_s);
    input.shoulder_m.push_back(sample.bodyAxes_m[algo::kShoulder]);
    input.elbow_m.push_back(sample.bodyAxes_m[algo::kElbow]);
    input.hand_m.push_back(sample.bodyAxes_m[algo::kHand]);
    if (progress && frameCount > 0) progress("tracking", double(k + 1) / frameCount);
  }
}

// The marker stage's outcome as the trajectory stage's summary (report.json "tracking");
// refuses a recording without the shoulder, or without both the elbow and the hand.
TrackingSummary trackingSummaryOf(const MarkerStageSummary& m, const std::string& recordingDir,
                                  const ProcessSettings& settings) {
  if (m.markers[algo::kShoulder].missing3d == m.frames)
    throw ProcessError(recordingDir + ": the shoulder marker (id " +
                       std::to_string(settings.markers.tracker.markers.shoulderId) +
                       ") was never found with depth in " + std::to_string(m.frames) +
                       " frames (check --config [markers] dictionary and ids)");
  if (m.markers[algo::kElbow].missing3d == m.frames && m.markers[algo::kHand].missing3d == m.frames)
    throw ProcessError(recordingDir +
                       ": neither the elbow nor the hand marker was found with "
                       "depth in any of the " +
                       std::to_string(m.frames) + " frames");
  TrackingSummary tracking;
  tracking.frames = m.frames;
  for (int i = 0; i < algo::kMarkerCount; ++i) {
    const double n = std::max<std::size_t>(1, m.frames);
    tracking.markers.push_back({algo::kMarkerNames[i], m.markers[i].detected / n,
                                m.markers[i].tracked / n, m.markers[i].lost / n});
  }
  return tracking;
}

// Step 4: the files. report.json is the trajectory stage's report with the detailed tracking
// section and where each subject value came from; its timings_s.total is the whole run so
// far: the steps listed plus what no step covers (the replay loop between frames, the files
// just written).
void writeProcessOutputs(ProcessResult& result, const std::string& outDir,
                         Clock::time_point totalStart) {
  const auto writeStart = Clock::now();
  try {
    TrajectoryOutputs outputs;
    outputs.reportJson = false;
    writeTrajectoryOutputs(result.trajectory, outDir, outputs);
    result.timings.write_s = secondsSince(writeStart);
    result.timings.total_s = secondsSince(totalStart);
    double listed_s = 0;
    for (const auto& step : result.trajectory.timings) listed_s += step.duration_s;
    result.trajectory.unlistedTime_s = std::max(0.0, result.timings.total_s - listed_s);
    nlohmann::json report = nlohmann::json::parse(trajectoryReportJson(result.trajectory));
    report["tracking"] = nlohmann::json::parse(trackingReportJson(result));
    const SubjectSources& from = result.subjectSources;
    report["subject_source"] = {{"side", from.side},
                                {"upper_arm_length_m", from.upperArm},
                                {"forearm_length_m", from.forearm},
                                {"height_m", from.height},
                                {"mass_kg", from.mass},
                                {"sex", from.sex}};
    const std::string path = (std::filesystem::path(outDir) / "report.json").string();
    std::ofstream out(path);
    out << report.dump(2) << "\n";
    if (!out.flush()) throw std::runtime_error(path + ": cannot write");
  } catch (const std::runtime_error& e) {
    throw ProcessError(e.what());
  }
}

}  // namespace

ProcessResult processRecording(const std::string& recordingDir, const std::string& outDir,
                               const ProcessSettings& settings, const ProcessProgress& progress) {
  const auto totalStart = Clock::now();
  ProcessResult result;

  // 1. The input, the subject and the marker pipeline.
  auto stepStart = Clock::now();
  OpenInput in = openInput(recordingDir, settings);
  const algo::Subject subject =
      resolveSubject(in.replay ? in.replay->recording().subject : std::nullopt, settings,
                     recordingDir, result.subjectSources);
  if (in.replay && in.replay->pairedFrameCount() == 0)
    throw ProcessError(recordingDir + ": no colour frame has a depth frame within " +
                       std::to_string(settings.maxPairGap_s) + " s (depth.txt)");
  result.markerSettings = markerSettingsFor(settings, subject.side);
  result.timings.open_s = secondsSince(stepStart);
  // Neither camera.json's nor a measured mounting: gravity from the first seconds.
  stepStart = Clock::now();
  // The probe has the input to itself: OpenNI2 plays one .oni to every opening of it, and
  // reopening is its only rewind.
  if (!in.info.bodyFromCamera && !result.markerSettings.mounting) {
    in.camera->close();
    result.markerSettings.gravity = measureRecordingGravity(recordingDir, settings);
    in = openInput(recordingDir, settings);
  }
  result.timings.mounting_s = secondsSince(stepStart);
  stepStart = Clock::now();
  std::optional<MarkerPipeline> markers;
  try {
    markers.emplace(in.info, result.markerSettings);
  } catch (const std::invalid_argument& e) {
    throw ProcessError(std::string("marker settings: ") + e.what());
  }
  if (const hal::Status s = in.camera->start(); !s) throw ProcessError(s.message());
  result.timings.open_s += secondsSince(stepStart);

  // 2. Detection-tracking and depth lifting.
  TrajectoryInput input;
  input.subject = subject;
  input.source = "recording " + recordingDir;
  trackMarkers(*in.camera, *markers, in.replay ? in.replay->frameCount() : 0, recordingDir,
               progress, input, result.timings.decode_s);
  in.camera->close();
  result.markers = markers->summary();
  result.timings.tracking_s = result.markers.trackingTime_s;
  result.timings.lifting_s = result.markers.liftingTime_s;
  input.tracking = trackingSummaryOf(result.markers, recordingDir, settings);

  // 3. The trajectory stage (resampling, gap filling, low-pass, constrained IK).
  stepStart = Clock::now();
  try {
    result.trajectory = runTrajectoryStage(input, settings.trajectory, progress);
  } catch (const std::invalid_argument& e) {
    throw ProcessError(e.what());
  }
  result.timings.trajectory_s = secondsSince(stepStart);
  result.trajectory.timings.insert(result.trajectory.timings.begin(),
                                   {{"open", result.timings.open_s},
                                    {"mounting", result.timings.mounting_s},
                                    {"decode", result.timings.decode_s},
                                    {"tracking", result.timings.tracking_s},
                                    {"depth_lifting", result.timings.lifting_s}});

  // 4. The files.
  writeProcessOutputs(result, outDir, totalStart);
  result.timings.total_s = secondsSince(totalStart);
  return result;
}

std::string trackingReportJson(const ProcessResult& r) {
  using nlohmann::json;
  const MarkerStageSummary& m = r.markers;
  const TrajectoryResult& t = r.trajectory;
  const double n = std::max<std::size_t>(1, m.frames);
  json markers = json::object();
  for (int i = 0; i < algo::kMarkerCount; ++i) {
    const MarkerStageCounts& c = m.markers[i];
    json entry = {{"detected", c.detected / n},
                  {"tracked", c.tracked / n},
                  {"tracked_by_blob", c.byBlob / n},
                  {"lost", c.lost / n},
                  {"out_of_view", c.outOfView / n},
                  {"no_depth", c.noDepth / n},
                  {"missing_3d", c.missing3d / n}};
    if (i < static_cast<int>(t.gapFill.size())) {
      const algo::GapFillReport& g = t.gapFill[i];
      std::size_t occluded = 0;
      for (const algo::OcclusionSegment& s : g.occlusions)
        occluded += s.lastIndex - s.firstIndex + 1;
      entry["gaps_filled"] = g.gapsFilled;
      entry["samples_gap_filled"] = g.samplesFilled;
      entry["occlusion_segments"] = g.occlusions.size();
      entry["samples_left_to_occlusion_ik"] = occluded;
    }
    markers[algo::kMarkerNames[i]] = entry;
  }
  json report = {
      {"input_frames", m.frames},
      {"frames_with_depth", m.framesWithDepth},
      {"measured_rate_Hz", m.measuredRate_Hz()},
      {"median_frame_interval_s", m.medianInterval_s},
      {"max_frame_interval_s", m.maxInterval_s},
      {"body_from_camera", m.mounting.bodyFromCamera},
      {"body_from_camera_source", m.mounting.source},
      {"mounting", mountingReport(m, r.markerSettings)},
      {"markers", markers},
      {"detector_runs",
       {{"full_frame", m.fullFrameDetections},
        {"roi", m.roiDetections},
        {"klt_marker_frames", m.kltMarkerFrames},
        {"blob_searches", m.blobSearches}}},
      {"timings_s",
       {{"open", r.timings.open_s},
        {"mounting", r.timings.mounting_s},
        {"decode", r.timings.decode_s},
        {"tracking", r.timings.tracking_s},
        {"depth_lifting", r.timings.lifting_s},
        {"trajectory", r.timings.trajectory_s},
        {"write", r.timings.write_s},
        {"total", r.timings.total_s}}},
      {"tracking_ms_per_frame", m.frames > 0 ? 1e3 * m.trackingTime_s / m.frames : 0.0},
      {"settings", settingsJson(r.markerSettings)},
  };
  return report.dump();
}

}  // namespace armcap::daemon
