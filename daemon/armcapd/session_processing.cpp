// The thin adapters between armcapd's storage and the marker and trajectory pipelines.
#include <armcap/daemon/session_processing.h>

#include <armcap/algo/depth_lifting.h>
#include <armcap/hal/camera_sim.h>

#include <nlohmann/json.hpp>

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace armcap::daemon {

int storedMarkerState(algo::MarkerState state) {
  switch (state) {
    case algo::MarkerState::Detected:
      return 1;
    case algo::MarkerState::Tracked:
      return 2;
    case algo::MarkerState::Lost:
      return 0;
  }
  return 0;
}

namespace {

class TrackingSampler final : public FrameSampler {
 public:
  TrackingSampler(const hal::CameraInfo& camera, const MarkerPipelineSettings& settings,
                  std::shared_ptr<const ProtocolScene> truthScene)
      : pipeline_(camera, settings), truthScene_(std::move(truthScene)) {}

  SampleRow sample(const hal::Frame& frame, const hal::Camera& camera) override {
    const MarkerSample m = pipeline_.process(frame);
    SampleRow row;
    row.frameNumber = static_cast<int64_t>(frame.number);
    row.deviceTime_s = frame.deviceTime_s;
    row.hostTime_s = frame.hostMonotonic_s;
    for (int k = 0; k < kMarkerCount; ++k) {
      MarkerObservation& o = row.markers[k];
      o.state = storedMarkerState(m.state[k]);
      if (m.state[k] != algo::MarkerState::Lost) {
        o.u_px = m.centre_px[k].u;
        o.v_px = m.centre_px[k].v;
      }
      if (!algo::isMissing(m.camera_m[k]))
        o.position_m = {m.camera_m[k].x, m.camera_m[k].y, m.camera_m[k].z};
    }
    if (truthScene_) {
      if (const auto* sim = dynamic_cast<const hal::CameraSim*>(&camera)) {
        const SimTruth truth = truthScene_->truthAt(sim->lastSceneTime_s());
        std::array<double, 4> deg;
        for (int j = 0; j < 4; ++j) deg[j] = algo::rad2deg(truth.theta[j]);
        row.truthDeg = deg;
      }
    }
    return row;
  }

  std::array<double, 9> bodyFromCamera() const override {
    return pipeline_.summary().mounting.bodyFromCamera;
  }

  MountingChoice mounting() const override { return pipeline_.summary().mounting; }

 private:
  MarkerPipeline pipeline_;
  std::shared_ptr<const ProtocolScene> truthScene_;
};

// report.json (the text kept in the database and the file alike) with the session's mounting
// as it was recorded: calibrated or assumed, and whether the camera had moved since.
void addSessionMounting(SessionResult& result, const std::string& mountingJson) {
  const nlohmann::json mounting = nlohmann::json::parse(mountingJson, nullptr, false);
  if (!mounting.is_object()) return;
  auto withMounting = [&](const std::string& text) {
    nlohmann::json report = nlohmann::json::parse(text, nullptr, false);
    if (!report.is_object()) return text;
    report["session_mounting"] = mounting;
    return report.dump(2) + "\n";
  };
  result.reportJson = withMounting(result.reportJson);
  for (auto& [name, content] : result.files)
    if (name == "report.json") content = withMounting(content);
}

// Thrown out of the stage's progress callback to stop a cancelled job between steps.
struct Cancelled {};

std::string readFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<std::pair<std::string, double>> namedMeasures(const algo::MeasureValues& values) {
  std::vector<std::pair<std::string, double>> out;
  for (int k = 0; k < algo::kMeasureCount; ++k)
    out.emplace_back(algo::measureInfo(static_cast<algo::Measure>(k)).name, values[k]);
  return out;
}

}  // namespace

std::unique_ptr<FrameSampler> makeTrackingSampler(const hal::CameraInfo& camera,
                                                  const MarkerPipelineSettings& settings,
                                                  std::shared_ptr<const ProtocolScene> truthScene) {
  return std::make_unique<TrackingSampler>(camera, settings, std::move(truthScene));
}

TrajectoryInput trajectoryInputFromSamples(const std::vector<SampleRow>& samples,
                                           const std::array<double, 9>& bodyFromCamera,
                                           const algo::Subject& subject) {
  TrajectoryInput input;
  input.subject = subject;
  input.source = "armcapd session samples";
  algo::Mat3 rotation;
  std::copy(bodyFromCamera.begin(), bodyFromCamera.end(), rotation.begin());
  for (const SampleRow& row : samples) {
    if (!input.time_s.empty() && !(row.deviceTime_s > input.time_s.back())) continue;
    std::array<algo::Vec3, 3> camera;
    for (int k = 0; k < kMarkerCount; ++k) camera[k] = row.markers[k].position_m;
    // B's axes with the camera's origin, as `armcap process` gives them: the IK measures the
    // arm from each sample's shoulder itself, and the metrics need the shoulder's own motion.
    input.time_s.push_back(row.deviceTime_s);
    input.shoulder_m.push_back(algo::rotate(rotation, camera[0]));
    input.elbow_m.push_back(algo::rotate(rotation, camera[1]));
    input.hand_m.push_back(algo::rotate(rotation, camera[2]));
  }
  return input;
}

algo::Subject subjectFrom(const SubjectRow& row) {
  algo::Subject s;
  s.side = algo::parseSide(row.side).value_or(algo::Side::Right);  // checked when stored
  s.upperArm_m = row.upperArmLength_m > 0 ? row.upperArmLength_m : algo::kNaN;
  s.forearm_m = row.forearmLength_m > 0 ? row.forearmLength_m : algo::kNaN;
  s.body.height_m = row.height_m;
  s.body.mass_kg = row.mass_kg;
  s.body.sex = row.sex == "female" ? algo::Sex::Female : algo::Sex::Male;
  s.bodyGiven = true;
  return s;
}

void preparePrivateWorkDir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);  // a link is removed, never followed
  if (ec) throw std::runtime_error(dir + ": cannot clear: " + ec.message());
  if (::mkdir(dir.c_str(), 0700) != 0 || ::chmod(dir.c_str(), 0700) != 0)
    throw std::runtime_error(dir + ": cannot create: " + std::strerror(errno));
}

SessionResult sessionResultFrom(const TrajectoryResult& result, const std::string& workDir) {
  SessionResult out;
  const std::vector<std::array<double, 4>> angles = anglesDeg(result);
  for (size_t i = 0; i < angles.size(); ++i) {
    AngleRow row;
    row.time_s = result.grid.time_s(i);
    row.anglesDeg = angles[i];
    out.angles.push_back(row);
  }
  for (int j = 0; j < 4; ++j) {
    const algo::JointRange& r = result.metrics.joints[j];
    if (r.samples > 0)
      out.summary.push_back(
          {algo::kJointNames[j], r.min_deg, r.max_deg, r.range_deg, r.peakVelocity_degps});
  }
  out.metrics = storedMetricsFrom(result.metrics);
  out.reportJson = trajectoryReportJson(result);

  // The files of daemon/armcap/cli.md, written by the stage's own writers into a folder of
  // the private work folder (mkdtemp: 0700, a name of its own) and kept in the database.
  namespace fs = std::filesystem;
  std::string pattern = workDir + "/result-XXXXXX";
  if (!::mkdtemp(pattern.data()))
    throw std::runtime_error(workDir + ": cannot create a folder for the result files: " +
                             std::strerror(errno));
  const fs::path dir = pattern;
  writeTrajectoryOutputs(result, dir.string());
  for (const char* name : {"angles.csv", "angles.mot", "markers.trc", "report.json", "metrics.json"})
    if (fs::exists(dir / name)) out.files.emplace_back(name, readFile(dir / name));
  std::error_code ignored;
  fs::remove_all(dir, ignored);
  return out;
}

SessionMetricsRow storedMetricsFrom(const algo::SessionMetrics& m) {
  SessionMetricsRow row;
  row.status = algo::toString(m.status);
  row.reliableFraction = m.reliableFraction;
  row.movements = static_cast<int>(m.movements.size());
  row.measuredMovements = static_cast<int>(m.measuredMovements);
  for (int k = 0; k < algo::kMeasureCount; ++k)
    row.measures.push_back({algo::measureInfo(static_cast<algo::Measure>(k)).name, m.median[k],
                            m.smallestRealDifference[k], static_cast<int>(m.definedCount[k])});
  for (std::size_t i = 0; i < m.movements.size(); ++i) {
    const algo::MovementMetrics& mv = m.movements[i];
    MovementRow r;
    r.index = static_cast<int>(i) + 1;
    r.start_s = mv.start_s;
    r.end_s = mv.end_s;
    r.status = algo::toString(mv.status);
    if (mv.status == algo::MovementStatus::Measured) r.measures = namedMeasures(mv.values);
    row.movementRows.push_back(r);
  }
  return row;
}

JobProcessor makeSessionProcessor(std::string databasePath, std::string workDir,
                                  TrajectorySettings settings) {
  return [databasePath, workDir, settings](const SessionInfo& session,
                                           const std::vector<SampleRow>& samples,
                                           const std::atomic<bool>& cancel) {
    JobOutcome outcome;
    algo::Subject subject;
    {
      Storage storage(databasePath);
      if (session.subjectId > 0)
        if (auto row = storage.subject(session.subjectId)) subject = subjectFrom(*row);
    }
    const std::array<double, 9> rotation = session.bodyFromCamera
                                               ? *session.bodyFromCamera
                                               : algo::defaultBodyFromCamera(subject.side);
    const TrajectoryInput input = trajectoryInputFromSamples(samples, rotation, subject);
    if (input.time_s.size() < 2) {
      outcome.error = "session " + std::to_string(session.id) + " has " +
                      std::to_string(input.time_s.size()) + " usable samples; nothing to process";
      return outcome;
    }
    try {
      const TrajectoryResult result =
          runTrajectoryStage(input, settings, [&](const std::string&, double) {
            if (cancel) throw Cancelled{};
          });
      if (cancel) return outcome;
      outcome.result = sessionResultFrom(result, workDir);
      addSessionMounting(outcome.result, session.mounting);
      outcome.succeeded = true;
    } catch (const Cancelled&) {
      outcome.error = "cancelled";
    } catch (const std::exception& e) {
      outcome.error = e.what();
    }
    return outcome;
  };
}

}  // namespace armcap::daemon
