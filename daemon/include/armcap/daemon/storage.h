// armcapd's database: sessions, captured samples, results and jobs in one SQLite file.
#pragma once

#include <armcap/algo/types.h>

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace armcap::daemon {

/// A database that cannot be opened, migrated or written: what() names the operation and
/// SQLite's message ("armcap.db: insert samples: database or disk is full"). full() tells a
/// full disk (or SQLite's page limit, SQLITE_FULL) from every other failure, because only
/// that one goes away by itself once space is freed.
class StorageError : public std::runtime_error {
 public:
  explicit StorageError(const std::string& what, bool full = false)
      : std::runtime_error(what), full_(full) {}
  bool full() const { return full_; }

 private:
  bool full_;
};

inline constexpr double kMissing = std::numeric_limits<double>::quiet_NaN();

/// The three markers in storage order (hal/recording.md ids 0, 1, 2).
enum class MarkerSlot { Shoulder = 0, Elbow = 1, Hand = 2 };
inline constexpr int kMarkerCount = 3;

/// One marker in one frame, as the live tracker saw it.
struct MarkerObservation {
  double u_px = kMissing;  ///< image position; NaN when not seen
  double v_px = kMissing;
  algo::Vec3 position_m = algo::kMissingVec3;  ///< camera frame (algo/kinematics.md C), metres
  int state = 0;  ///< tracker state: 0 lost, 1 detected, 2 tracked (storedMarkerState())
};

/// One captured frame: its times, the three markers and, for simulated sessions, the truth.
struct SampleRow {
  int64_t frameNumber = 0;
  double deviceTime_s = 0;  ///< camera time base; what the offline chain resamples on
  double hostTime_s = 0;    ///< CLOCK_MONOTONIC at arrival
  std::array<MarkerObservation, kMarkerCount> markers;
  /// Simulator ground truth (algo/kinematics.md angles, degrees); absent for real cameras.
  std::optional<std::array<double, 4>> truthDeg;
};

/// A session's life cycle (the "state" of GET /api/v1/sessions, daemon/daemon.md).
enum class SessionState { Recording, Queued, Processing, Done, Failed, Interrupted };
const char* sessionStateName(SessionState state);
/// The state of a name sessionStateName() gives; Failed for any other text.
SessionState parseSessionState(const std::string& name);

/// Why a recording ended. StorageFull: the database could not take more samples (disk full);
/// the session keeps every sample of the batches committed before.
enum class EndReason {
  None,
  Button,
  Api,
  MaxDuration,
  CameraLost,
  Shutdown,
  Interrupted,
  StorageFull
};
const char* endReasonName(EndReason reason);
/// The reason of a name endReasonName() gives; None for any other text.
EndReason parseEndReason(const std::string& name);

/// Who was recorded (subject.json of hal/recording.md).
struct SubjectRow {
  int64_t id = 0;
  std::string name;
  std::string side = "right";
  double upperArmLength_m = 0;  ///< 0 = estimate from the data
  double forearmLength_m = 0;
  double height_m = 1.75;
  double mass_kg = 75;
  std::string sex = "male";
};

struct SessionInfo {
  int64_t id = 0;  ///< never reused on this box, also after a delete
  std::string uid;  ///< a random UUID, unique across boxes (the clinic hub's key)
  int64_t subjectId = 0;
  SessionState state = SessionState::Recording;
  std::string startedAt;  ///< ISO 8601 UTC, "2026-12-12T07:01:02Z"
  double startedUnix_s = 0;
  double duration_s = 0;  ///< last minus first sample time (device clock)
  EndReason endReason = EndReason::None;
  bool cutShort = false;      ///< camera lost, shutdown or crash before the user stopped it
  std::string camera;         ///< backend and device
  std::string recordingPath;  ///< images kept ([session] keep_recording); "" = none
  std::string error;          ///< why processing failed
  /// p_B = R_BC p_C (row-major) of the camera that recorded it; absent = default mounting.
  std::optional<std::array<double, 9>> bodyFromCamera;
  int64_t sampleCount = 0;
  /// Where bodyFromCamera came from, a JSON object ("" = not recorded):
  ///   {"calibrated": bool, "status": "calibrated" | "mounting assumed (not calibrated)",
  ///    "source": "camera.json" | "mounting file PATH" | "default mounting (right arm)",
  ///    "measured_at": ISO 8601 or null, "tilt_deg": number or null}
  std::string mounting;
  /// Raised by every change to the session or its result; never lowered or reused on this
  /// box (the change feed of sessionsChangedAfter()).
  int64_t changeNumber = 0;
  /// Retention removed its samples and files once the clinic hub confirmed it holds them
  /// (removeHeldSamples); sampleCount still counts the samples captured.
  bool samplesRemoved = false;
};

/// What acknowledgeHeld() made of the hub's word.
enum class HeldAcknowledgement {
  Recorded,            ///< kept: retention may remove the samples once the session is old
  NoSuchSession,       ///< no session has that uid (deleted, or another kiosk's)
  StillRecording,      ///< its samples are not complete yet
  SampleCountDiffers,  ///< the hub holds another number of samples than the kiosk has
};
const char* heldAcknowledgementText(HeldAcknowledgement outcome);

/// One row of angles.csv (daemon/armcap/cli.md): NaN = not estimated.
struct AngleRow {
  double time_s = 0;
  std::array<double, 4> anglesDeg{kMissing, kMissing, kMissing, kMissing};
};

/// Per joint range of motion over a session.
struct JointSummary {
  std::string joint;  ///< "shoulder_flexion", ... (algo/kinematics.md names)
  double min_deg = 0;
  double max_deg = 0;
  double range_deg = 0;
  double peakVelocity_degps = kMissing;  ///< peak |dθ/dt| over the session; NaN = unknown
};

/// One movement of a processed session (metrics.json "movements").
struct MovementRow {
  int index = 0;          ///< 1, 2, ... in time order
  double start_s = 0;     ///< onset and offset on the angles' time base, seconds
  double end_s = 0;
  std::string status;     ///< "measured", "unreliable_samples", "cut_off" (algo/metrics.h)
  /// Measure name (metrics.h measureInfo) -> value; NaN = not defined. Empty unless measured.
  std::vector<std::pair<std::string, double>> measures;
};

/// A session's movement metrics: the summary the progress view lists and its movements.
struct SessionMetricsRow {
  std::string status;  ///< "ok", "no_movement", "no_reliable_movement", "not_enough_data"
  double reliableFraction = 0;
  int movements = 0;
  int measuredMovements = 0;
  /// One measure over the session's measured movements.
  struct Summary {
    std::string measure;                   ///< metrics.h measureInfo name
    double median = kMissing;              ///< NaN: no movement defines it
    double smallestRealDifference = kMissing;  ///< NaN: fewer than 2 movements define it
    int movements = 0;                     ///< measured movements that define it
  };
  std::vector<Summary> measures;
  std::vector<MovementRow> movementRows;  ///< filled by sessionMetrics(), not by progress()
};

/// One row of the progress view: a processed session and its summary.
struct ProgressRow {
  SessionInfo session;
  SessionMetricsRow metrics;
};

/// What the nightly job stores for a session.
struct SessionResult {
  std::vector<AngleRow> angles;
  std::vector<JointSummary> summary;
  std::string reportJson;  ///< report.json of daemon/armcap/cli.md
  /// The movements and their measures; absent: none stored (the session keeps no metrics).
  std::optional<SessionMetricsRow> metrics;
  /// The exported files by name ("angles.csv", "angles.mot", "markers.trc", "report.json",
  /// "metrics.json").
  std::vector<std::pair<std::string, std::string>> files;
};

enum class JobState { Queued, Running, Done, Failed };
const char* jobStateName(JobState state);

struct JobInfo {
  int64_t id = 0;
  int64_t sessionId = 0;
  JobState state = JobState::Queued;
  int tries = 0;  ///< times the job was started
  std::string error;
};

/// What recoverAfterCrash() found.
struct RecoveryReport {
  int interruptedSessions = 0;  ///< were recording: now interrupted, cut short and queued
  int requeuedJobs = 0;         ///< were running: queued again
  int failedJobs = 0;           ///< were running with no tries left: failed
};

/// One connection to the database. Opening creates the file, switches it to WAL and
/// migrates the schema (PRAGMA user_version). Every statement is prepared once and reused.
///
/// Threads: a Storage object is used by one thread at a time. Other threads (the sample
/// writer, the job thread, the REST API) open their own Storage on the same file: WAL lets
/// readers proceed while one writer commits, and a busy timeout covers writer contention.
class Storage {
 public:
  /// Opens (creating if needed) and migrates; throws StorageError.
  explicit Storage(const std::string& path);
  ~Storage();
  Storage(const Storage&) = delete;
  Storage& operator=(const Storage&) = delete;

  /// The schema version this build writes; the file's version after opening.
  static int currentSchemaVersion();
  int schemaVersion();
  /// PRAGMA integrity_check: "ok" or SQLite's first complaint.
  std::string integrityCheck();

  // Subjects and settings.
  int64_t addSubject(const SubjectRow& subject);
  /// The id of an identical subject row, or a new one (sessions reference their subject).
  int64_t findOrAddSubject(const SubjectRow& subject);
  std::optional<SubjectRow> subject(int64_t id);
  void setSetting(const std::string& key, const std::string& value);
  std::optional<std::string> setting(const std::string& key);
  /// This database's identity (a UUID made once, when the file was created or migrated to
  /// schema 8): change numbers are only comparable under the same identity.
  std::string databaseId();

  // Sessions.
  int64_t createSession(int64_t subjectId, const std::string& camera, double startedUnix_s);
  /// Ends a recording: state Queued, duration from its samples.
  void finishSession(int64_t id, EndReason reason, bool cutShort);
  void setSessionState(int64_t id, SessionState state, const std::string& error = "");
  void setRecordingPath(int64_t id, const std::string& path);
  void setBodyFromCamera(int64_t id, const std::array<double, 9>& rotation);
  /// SessionInfo::mounting's JSON text.
  void setSessionMounting(int64_t id, const std::string& mountingJson);
  std::optional<SessionInfo> session(int64_t id);
  /// Newest first; sinceUnix_s filters on the start time.
  std::vector<SessionInfo> sessions(double sinceUnix_s, int limit);
  /// Sessions whose change number is above changeNumber, in change order (oldest change
  /// first): what a puller holding that cursor has not seen.
  std::vector<SessionInfo> sessionsChangedAfter(int64_t changeNumber, int limit);
  /// The session and everything derived from it; false if it did not exist.
  bool deleteSession(int64_t id);

  // The clinic hub's acknowledgements and retention (daemon/daemon.md "Retention").
  /// Records that the hub holds the session `uid` with `samplesHeld` samples, when the
  /// session has ended and has exactly that many (a repeat replaces the time). Touches no
  /// session row: the change number stays.
  HeldAcknowledgement acknowledgeHeld(const std::string& uid, int64_t samplesHeld, double nowUnix_s);
  /// Sessions whose samples retention may remove: done, started before startedBeforeUnix_s,
  /// acknowledged by the hub with the samples they have, not removed yet; oldest first.
  std::vector<SessionInfo> sessionsHeldByHub(double startedBeforeUnix_s);
  /// Removes the session's samples and its large result files (angles.csv, angles.mot,
  /// markers.trc: the samples' and angles' other forms) in one transaction, when it is still
  /// one of sessionsHeldByHub(startedBeforeUnix_s); the session row, its angles, joint
  /// summary, report.json and metrics.json stay, its change number too. False when it no
  /// longer qualifies.
  bool removeHeldSamples(int64_t id, double startedBeforeUnix_s, double nowUnix_s);

  // Samples: one transaction per call.
  void insertSamples(int64_t sessionId, const std::vector<SampleRow>& rows);
  std::vector<SampleRow> samples(int64_t sessionId);
  /// At most `limit` samples with a frame number above afterFrame, in frame order: one page
  /// of a long session (GET /api/v1/sessions/{id}/samples?after_frame=&limit=).
  std::vector<SampleRow> samplesAfter(int64_t sessionId, int64_t afterFrame, int limit);
  int64_t sampleCount(int64_t sessionId);

  // Results (replaces an earlier result of the same session).
  void storeResult(int64_t sessionId, const SessionResult& result);
  std::vector<AngleRow> angles(int64_t sessionId);
  std::vector<JointSummary> jointSummary(int64_t sessionId);
  /// The stored movement metrics of a session with its movements; nullopt when none.
  std::optional<SessionMetricsRow> sessionMetrics(int64_t sessionId);
  /// Every session with stored metrics started in [sinceUnix_s, untilUnix_s), oldest first,
  /// summaries only.
  std::vector<ProgressRow> progress(double sinceUnix_s, double untilUnix_s);
  std::optional<std::string> resultFile(int64_t sessionId, const std::string& name);
  /// The simulator's truth of a session as angle rows at the samples' device times.
  std::vector<AngleRow> truthAngles(int64_t sessionId);

  // Jobs.
  /// Queues the session for processing unless a job is already queued or running for it.
  int64_t enqueueJob(int64_t sessionId);
  /// The oldest queued job, now Running with one more try (session: Processing).
  std::optional<JobInfo> claimNextJob();
  /// Done (session Done), or back to Queued / Failed after a failure, by tries left.
  void finishJob(int64_t jobId, bool succeeded, const std::string& error, int maxTries);
  /// A running job given up without fault (a recording started): queued again, try refunded.
  void requeueJob(int64_t jobId);
  std::optional<JobInfo> job(int64_t jobId);
  std::optional<JobInfo> jobForSession(int64_t sessionId);
  /// Queued plus running jobs.
  int queueLength();

  /// After a crash or kill -9: recording sessions become Interrupted (cut short, queued),
  /// running jobs queued again or failed when maxTries are used up.
  RecoveryReport recoverAfterCrash(int maxTries);

  /// Test hook: the file as another build left it: migrations up to version only, then sql
  /// run as is. A version above currentSchemaVersion() just sets user_version (a newer build).
  static void createAtVersion(const std::string& path, int version, const std::string& sql = "");

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Wall clock as ISO 8601 UTC ("2026-12-12T07:01:02Z").
std::string isoUtc(double unix_s);

}  // namespace armcap::daemon
