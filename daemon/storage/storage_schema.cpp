// Storage's SQLite-free half: state names, time formatting and the schema migrations' text.
#include "schema.h"

#include <time.h>

#include <cmath>
#include <ctime>

namespace armcap::daemon {

const char* sessionStateName(SessionState state) {
  switch (state) {
    case SessionState::Recording:
      return "recording";
    case SessionState::Queued:
      return "queued";
    case SessionState::Processing:
      return "processing";
    case SessionState::Done:
      return "done";
    case SessionState::Failed:
      return "failed";
    case SessionState::Interrupted:
      return "interrupted";
  }
  return "?";
}

const char* endReasonName(EndReason reason) {
  switch (reason) {
    case EndReason::None:
      return "";
    case EndReason::Button:
      return "button";
    case EndReason::Api:
      return "api";
    case EndReason::MaxDuration:
      return "max_duration";
    case EndReason::CameraLost:
      return "camera_lost";
    case EndReason::Shutdown:
      return "shutdown";
    case EndReason::Interrupted:
      return "interrupted";
    case EndReason::StorageFull:
      return "storage_full";
  }
  return "";
}

const char* jobStateName(JobState state) {
  switch (state) {
    case JobState::Queued:
      return "queued";
    case JobState::Running:
      return "running";
    case JobState::Done:
      return "done";
    case JobState::Failed:
      return "failed";
  }
  return "?";
}

std::string isoUtc(double unix_s) {
  const time_t seconds = static_cast<time_t>(std::floor(unix_s));
  tm parts{};
  gmtime_r(&seconds, &parts);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &parts);
  return text;
}

SessionState parseSessionState(const std::string& s) {
  for (SessionState v : {SessionState::Recording, SessionState::Queued, SessionState::Processing,
                         SessionState::Done, SessionState::Failed, SessionState::Interrupted})
    if (s == sessionStateName(v)) return v;
  return SessionState::Failed;
}

EndReason parseEndReason(const std::string& s) {
  for (EndReason v :
       {EndReason::Button, EndReason::Api, EndReason::MaxDuration, EndReason::CameraLost,
        EndReason::Shutdown, EndReason::Interrupted, EndReason::StorageFull})
    if (s == endReasonName(v)) return v;
  return EndReason::None;
}

JobState parseJobState(const std::string& s) {
  for (JobState v : {JobState::Queued, JobState::Running, JobState::Done, JobState::Failed})
    if (s == jobStateName(v)) return v;
  return JobState::Failed;
}

double nowUnix() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Migration i takes the schema from version i to i + 1. Append only: never edit a shipped one.
const char* const kMigrations[] = {
    // 0 -> 1: the first schema.
    R"sql(
CREATE TABLE subjects(
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL DEFAULT '',
  side TEXT NOT NULL,
  upper_arm_length_m REAL NOT NULL DEFAULT 0,
  forearm_length_m REAL NOT NULL DEFAULT 0,
  height_m REAL NOT NULL,
  mass_kg REAL NOT NULL,
  sex TEXT NOT NULL,
  created_at TEXT NOT NULL);
CREATE TABLE settings(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE sessions(
  id INTEGER PRIMARY KEY,
  subject_id INTEGER REFERENCES subjects(id) ON DELETE SET NULL,
  state TEXT NOT NULL,
  started_at TEXT NOT NULL,
  started_unix REAL NOT NULL,
  duration_s REAL NOT NULL DEFAULT 0,
  end_reason TEXT NOT NULL DEFAULT '',
  cut_short INTEGER NOT NULL DEFAULT 0,
  camera TEXT NOT NULL DEFAULT '',
  recording_path TEXT NOT NULL DEFAULT '',
  error TEXT NOT NULL DEFAULT '');
CREATE TABLE samples(
  session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  frame INTEGER NOT NULL,
  device_time_s REAL NOT NULL,
  host_time_s REAL NOT NULL,
  m0_u REAL, m0_v REAL, m0_x REAL, m0_y REAL, m0_z REAL, m0_state INTEGER NOT NULL,
  m1_u REAL, m1_v REAL, m1_x REAL, m1_y REAL, m1_z REAL, m1_state INTEGER NOT NULL,
  m2_u REAL, m2_v REAL, m2_x REAL, m2_y REAL, m2_z REAL, m2_state INTEGER NOT NULL,
  truth0_deg REAL, truth1_deg REAL, truth2_deg REAL, truth3_deg REAL,
  PRIMARY KEY(session_id, frame)) WITHOUT ROWID;
CREATE TABLE angles(
  session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  sample INTEGER NOT NULL,
  time_s REAL NOT NULL,
  shoulder_flexion_deg REAL, shoulder_abduction_deg REAL, shoulder_rotation_deg REAL,
  elbow_flexion_deg REAL,
  PRIMARY KEY(session_id, sample)) WITHOUT ROWID;
CREATE TABLE joint_summary(
  session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  joint TEXT NOT NULL,
  min_deg REAL NOT NULL, max_deg REAL NOT NULL, range_deg REAL NOT NULL,
  PRIMARY KEY(session_id, joint));
CREATE TABLE reports(
  session_id INTEGER PRIMARY KEY REFERENCES sessions(id) ON DELETE CASCADE,
  report_json TEXT NOT NULL,
  processed_at TEXT NOT NULL);
CREATE TABLE result_files(
  session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  name TEXT NOT NULL,
  content BLOB NOT NULL,
  PRIMARY KEY(session_id, name));
CREATE TABLE jobs(
  id INTEGER PRIMARY KEY,
  session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  state TEXT NOT NULL,
  tries INTEGER NOT NULL DEFAULT 0,
  error TEXT NOT NULL DEFAULT '',
  queued_at TEXT NOT NULL,
  updated_at TEXT NOT NULL);
CREATE INDEX jobs_by_state ON jobs(state, id);
)sql",
    // 1 -> 2: GET /api/v1/sessions?since= filters and sorts on the start time.
    R"sql(
CREATE INDEX sessions_by_start ON sessions(started_unix);
)sql",
    // 2 -> 3: the camera's installation rotation per session, so that a nightly job can
    // put the stored camera-frame markers into the body frame (algo/kinematics.md).
    R"sql(
ALTER TABLE sessions ADD COLUMN body_from_camera TEXT NOT NULL DEFAULT '';
)sql",
    // 3 -> 4: session and job ids are never reused after a DELETE (AUTOINCREMENT: a
    // bookmark, an export or a clinic system holding "session 2" must not reach other data;
    // ids deleted before this step are not known, so the sequence starts at the largest id
    // kept), and every session gets a random UUID, unique across kiosks (the clinic hub keys
    // on it). SQLite cannot add AUTOINCREMENT to a table: both are rebuilt with every row
    // (migrate() turns foreign keys off around the steps and checks them before committing).
    R"sql(
CREATE TABLE sessions_next(
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  subject_id INTEGER REFERENCES subjects(id) ON DELETE SET NULL,
  state TEXT NOT NULL,
  started_at TEXT NOT NULL,
  started_unix REAL NOT NULL,
  duration_s REAL NOT NULL DEFAULT 0,
  end_reason TEXT NOT NULL DEFAULT '',
  cut_short INTEGER NOT NULL DEFAULT 0,
  camera TEXT NOT NULL DEFAULT '',
  recording_path TEXT NOT NULL DEFAULT '',
  error TEXT NOT NULL DEFAULT '',
  body_from_camera TEXT NOT NULL DEFAULT '',
  uid TEXT NOT NULL UNIQUE DEFAULT (lower(
    hex(randomblob(4)) || '-' || hex(randomblob(2)) || '-4' || substr(hex(randomblob(2)), 2) ||
    '-' || substr('89ab', 1 + abs(random() % 4), 1) || substr(hex(randomblob(2)), 2) || '-' ||
    hex(randomblob(6)))));
INSERT INTO sessions_next(id, subject_id, state, started_at, started_unix, duration_s,
                          end_reason, cut_short, camera, recording_path, error, body_from_camera)
  SELECT id, subject_id, state, started_at, started_unix, duration_s, end_reason, cut_short,
         camera, recording_path, error, body_from_camera FROM sessions ORDER BY id;
DROP TABLE sessions;
ALTER TABLE sessions_next RENAME TO sessions;
CREATE INDEX sessions_by_start ON sessions(started_unix);
CREATE TABLE jobs_next(
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  state TEXT NOT NULL,
  tries INTEGER NOT NULL DEFAULT 0,
  error TEXT NOT NULL DEFAULT '',
  queued_at TEXT NOT NULL,
  updated_at TEXT NOT NULL);
INSERT INTO jobs_next(id, session_id, state, tries, error, queued_at, updated_at)
  SELECT id, session_id, state, tries, error, queued_at, updated_at FROM jobs ORDER BY id;
DROP TABLE jobs;
ALTER TABLE jobs_next RENAME TO jobs;
CREATE INDEX jobs_by_state ON jobs(state, id);
)sql",
    // 4 -> 5: where each session's body_from_camera came from (a calibration or the
    // default mounting), as the JSON object SessionInfo::mounting describes.
    R"sql(
ALTER TABLE sessions ADD COLUMN mounting TEXT NOT NULL DEFAULT '';
)sql",
    // 5 -> 6: movement metrics (algo/metrics.h): a summary per session and its measures'
    // medians for the progress view, its movements and their measures, and the session's
    // peak angular velocity per joint beside its range of motion.
    R"sql(
ALTER TABLE joint_summary ADD COLUMN peak_velocity_deg_s REAL;
CREATE TABLE session_metrics(
  session_id INTEGER PRIMARY KEY REFERENCES sessions(id) ON DELETE CASCADE,
  status TEXT NOT NULL,
  reliable_fraction REAL NOT NULL,
  movements INTEGER NOT NULL,
  measured_movements INTEGER NOT NULL);
CREATE TABLE session_measures(
  session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  measure TEXT NOT NULL,
  median REAL,
  smallest_real_difference REAL,
  movements INTEGER NOT NULL,
  PRIMARY KEY(session_id, measure)) WITHOUT ROWID;
CREATE TABLE movements(
  session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  movement INTEGER NOT NULL,
  start_s REAL NOT NULL,
  end_s REAL NOT NULL,
  status TEXT NOT NULL,
  PRIMARY KEY(session_id, movement)) WITHOUT ROWID;
CREATE TABLE movement_measures(
  session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  movement INTEGER NOT NULL,
  measure TEXT NOT NULL,
  value REAL,
  PRIMARY KEY(session_id, movement, measure)) WITHOUT ROWID;
)sql",
    // 6 -> 7: a change number per session, for pullers such as the clinic hub ("what changed
    // since my cursor"): one counter for the box, raised by every insert or update of a
    // session row and by every stored result, and never lowered (also not by a DELETE), so a
    // change is never numbered at or below one a puller has seen. Writers are serialised, so
    // a reader that sees number N also sees every number below it. Existing sessions are
    // numbered in id order.
    R"sql(
ALTER TABLE sessions ADD COLUMN change_number INTEGER NOT NULL DEFAULT 0;
CREATE TABLE change_counter(last INTEGER NOT NULL);
INSERT INTO change_counter VALUES((SELECT count(*) FROM sessions));
UPDATE sessions SET change_number = (SELECT count(*) FROM sessions AS s WHERE s.id <= sessions.id);
CREATE INDEX sessions_by_change ON sessions(change_number);
CREATE TRIGGER session_inserted AFTER INSERT ON sessions BEGIN
  UPDATE change_counter SET last = last + 1;
  UPDATE sessions SET change_number = (SELECT last FROM change_counter) WHERE id = NEW.id;
END;
CREATE TRIGGER session_updated AFTER UPDATE ON sessions
  WHEN NEW.change_number = OLD.change_number BEGIN
  UPDATE change_counter SET last = last + 1;
  UPDATE sessions SET change_number = (SELECT last FROM change_counter) WHERE id = NEW.id;
END;
CREATE TRIGGER session_result_stored AFTER INSERT ON reports BEGIN
  UPDATE change_counter SET last = last + 1;
  UPDATE sessions SET change_number = (SELECT last FROM change_counter) WHERE id = NEW.session_id;
END;
)sql",
    // 7 -> 8: the database's own identity, a random UUID made once: change numbers count
    // within one database, so a puller whose kiosk was reinstalled (a new file, numbers from
    // 1 again) sees a new identity and starts from 0 instead of skipping the new sessions.
    R"sql(
INSERT INTO settings(key, value) VALUES('database_id', lower(
    hex(randomblob(4)) || '-' || hex(randomblob(2)) || '-4' || substr(hex(randomblob(2)), 2) ||
    '-' || substr('89ab', 1 + abs(random() % 4), 1) || substr(hex(randomblob(2)), 2) || '-' ||
    hex(randomblob(6))));
)sql",
    // 8 -> 9: what the clinic hub confirmed it holds of each session (POST
    // /api/v1/sessions/acknowledge): the samples it holds, when, and when retention removed
    // the kiosk's samples and files of it. A table of its own, not columns of sessions: an
    // UPDATE of a session raises its change number, and neither the acknowledgement nor the
    // removal is a change a puller has to fetch again.
    R"sql(
CREATE TABLE hub_holds(
  session_id INTEGER PRIMARY KEY REFERENCES sessions(id) ON DELETE CASCADE,
  sample_count INTEGER NOT NULL,
  acknowledged_at TEXT NOT NULL,
  samples_removed_at TEXT);
)sql",
};
const int kSchemaVersion = sizeof kMigrations / sizeof kMigrations[0];

}  // namespace armcap::daemon
