// `armcap process`: a recording -> markers -> joint angles -> the files of daemon/armcap/cli.md.
//
// recording (hal replay) -> MarkerPipeline (detection-tracking, depth, body frame)
//   -> runTrajectoryStage (resample 30 Hz, gap fill, zero-phase low-pass, constrained IK)
//   -> markers.trc, angles.csv, angles.mot, report.json (+ its "tracking" section).
#pragma once

#include <armcap/daemon/marker_pipeline.h>
#include <armcap/daemon/trajectory_pipeline.h>

#include <functional>
#include <optional>
#include <stdexcept>
#include <string>

namespace armcap::daemon {

/// A recording or a setting that cannot be processed: one line fit for stderr, naming the
/// file (and line) or the setting.
class ProcessError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Subject values from one source (the command line, or the --config file's [subject]);
/// each value given replaces the one of the source below it, per key.
struct SubjectOverrides {
  std::optional<algo::Side> side;
  std::optional<double> upperArm_m;
  std::optional<double> forearm_m;
  std::optional<double> height_m;
  std::optional<double> mass_kg;
  std::optional<algo::Sex> sex;
};

/// Everything `armcap process` can be told (TOML --config: loadProcessConfig, settings.h).
struct ProcessSettings {
  MarkerPipelineSettings markers;  ///< [markers], [tracker], [depth]
  TrajectorySettings trajectory;   ///< [pipeline]
  /// Where the subject comes from, per key, first that gives it: subjectFlags, the
  /// recording's subject.json, subject (the --config file's [subject]), built-in defaults.
  /// A config file holds a clinic's defaults and must not turn a recording's own subject
  /// (its arm, its measured lengths) into another; the command line is the user's word.
  SubjectOverrides subject;       ///< [subject] of the config: under subject.json
  SubjectOverrides subjectFlags;  ///< the command line: over subject.json
  double maxPairGap_s = 0.02;     ///< colour/depth pairing window (hal/recording.md)
  /// .oni inputs only: a camera.json whose intrinsics and body_from_camera replace what
  /// OpenNI2 reports ("" = OpenNI2's FOV-derived intrinsics and the default mounting).
  std::string cameraJsonPath;
  /// A mounting file (`armcap calibrate`), used when the recording's camera.json has no
  /// body_from_camera ("" = none: gravity from the depth planes, else the default mounting).
  std::string mountingPath;
};

/// Host time spent per step of processRecording, seconds.
struct ProcessTimings {
  double open_s = 0;
  double mounting_s = 0;  ///< measuring gravity when the recording has no body_from_camera
  double decode_s = 0;  ///< reading and decoding the PNGs (the replay camera)
  double tracking_s = 0;
  double lifting_s = 0;
  double trajectory_s = 0;  ///< resampling, gap filling, filtering, IK
  double write_s = 0;
  double total_s = 0;
};

/// Where each subject value of a run came from: "command line", "subject.json", "config"
/// or "default" (lengths: estimated from the data). In report.json as "subject_source".
struct SubjectSources {
  std::string side = "default";
  std::string upperArm = "default";
  std::string forearm = "default";
  std::string height = "default";
  std::string mass = "default";
  std::string sex = "default";
};

struct ProcessResult {
  MarkerPipelineSettings markerSettings;  ///< as used (side from the subject)
  SubjectSources subjectSources;
  MarkerStageSummary markers;
  TrajectoryResult trajectory;
  ProcessTimings timings;
};

/// Progress: a stage name ("tracking", then the trajectory stage's names) and its fraction.
using ProcessProgress = std::function<void(const std::string& stage, double fraction)>;

/// Runs the whole pipeline on a recording directory and writes the outputs into outDir.
/// The mounting is chooseMounting()'s: camera.json's body_from_camera, else the mounting
/// file, else gravity measured on the recording's first seconds (accelerometer, or the depth
/// planes of 5 frames over 2 s), else the default mounting; report.json's "mounting" says
/// which and how sure.
/// Throws ProcessError for a malformed recording, impossible settings, or a recording in
/// which the markers were never found.
ProcessResult processRecording(const std::string& recordingDir, const std::string& outDir,
                               const ProcessSettings& settings,
                               const ProcessProgress& progress = {});

/// The "tracking" section of report.json as JSON text (an object): input frames, measured
/// frame rate, per marker the fractions detected / tracked / lost / no depth, gaps filled
/// and samples left to the occlusion IK, detector counts and per-stage timings.
std::string trackingReportJson(const ProcessResult& result);

}  // namespace armcap::daemon
