// The SQLite side of Storage: schema, migrations and every query (the one sqlite3.h user).
#include <armcap/daemon/storage.h>

#include "schema.h"

#include <armcap/algo/types.h>

#include <sqlite3.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <functional>
#include <map>

namespace armcap::daemon {

struct Storage::Impl {
  sqlite3* db = nullptr;
  std::string name;  // file name for messages
  std::map<std::string, sqlite3_stmt*> statements;

  // The movement metrics rows of one session (inside storeResult's transaction).
  void storeMetrics(int64_t sessionId, const SessionMetricsRow& metrics);

  // SQLITE_FULL is a disk that filled up (or max_page_count): the one failure the appliance
  // waits out instead of reporting as broken (StorageError::full()). Growing the WAL index
  // (-shm) on a full disk fails as an I/O error instead, with ENOSPC underneath.
  bool lastErrorIsFull() const {
    return db && ((sqlite3_extended_errcode(db) & 0xff) == SQLITE_FULL ||
                  sqlite3_system_errno(db) == ENOSPC);
  }

  [[noreturn]] void fail(const std::string& what) const {
    throw StorageError(name + ": " + what + ": " + (db ? sqlite3_errmsg(db) : "cannot open"),
                       lastErrorIsFull());
  }

  void exec(const char* sql, const char* what) {
    char* message = nullptr;
    if (sqlite3_exec(db, sql, nullptr, nullptr, &message) != SQLITE_OK) {
      const std::string text = message ? message : "?";
      sqlite3_free(message);
      throw StorageError(name + ": " + what + ": " + text, lastErrorIsFull());
    }
  }

  // A prepared statement, reset and cleared for reuse; prepared once per connection.
  sqlite3_stmt* prepare(const char* sql) {
    auto it = statements.find(sql);
    if (it != statements.end()) {
      sqlite3_reset(it->second);
      sqlite3_clear_bindings(it->second);
      return it->second;
    }
    sqlite3_stmt* stmt = nullptr;
    if (sqlite3_prepare_v3(db, sql, -1, SQLITE_PREPARE_PERSISTENT, &stmt, nullptr) != SQLITE_OK)
      fail(std::string("prepare \"") + sql + "\"");
    statements[sql] = stmt;
    return stmt;
  }

  // A prepared statement with its first parameter bound to id (the usual "WHERE id = ?").
  sqlite3_stmt* prepareWith(const char* sql, int64_t id) {
    sqlite3_stmt* stmt = prepare(sql);
    sqlite3_bind_int64(stmt, 1, id);
    return stmt;
  }

  // Every row of stmt through read(stmt), in order; stmt is reset for reuse.
  template <typename Read>
  auto allRows(sqlite3_stmt* stmt, const char* what, Read read) {
    std::vector<decltype(read(stmt))> out;
    while (row(stmt, what)) out.push_back(read(stmt));
    sqlite3_reset(stmt);
    return out;
  }

  // The first row of stmt through read(stmt), or nothing; stmt is reset for reuse.
  template <typename Read>
  auto firstRow(sqlite3_stmt* stmt, const char* what, Read read) {
    std::optional<decltype(read(stmt))> out;
    if (row(stmt, what)) out = read(stmt);
    sqlite3_reset(stmt);
    return out;
  }

  // Runs a statement to completion (no rows expected).
  void run(sqlite3_stmt* stmt, const char* what) {
    const int rc = sqlite3_step(stmt);
    if (rc != SQLITE_DONE && rc != SQLITE_ROW) fail(what);
    sqlite3_reset(stmt);
  }

  // Steps to the next row; false at the end.
  bool row(sqlite3_stmt* stmt, const char* what) {
    const int rc = sqlite3_step(stmt);
    if (rc == SQLITE_ROW) return true;
    if (rc != SQLITE_DONE) fail(what);
    return false;
  }

  // BEGIN IMMEDIATE ... COMMIT around fn, rolled back if fn or the COMMIT throws. A COMMIT
  // that fails (SQLITE_FULL while writing the WAL frames) may leave the transaction open, and
  // an open transaction would hold the write lock and fold every later call into it.
  void transaction(const std::function<void()>& fn, const char* what) {
    run(prepare("BEGIN IMMEDIATE"), what);
    try {
      fn();
      run(prepare("COMMIT"), what);
    } catch (...) {
      if (!sqlite3_get_autocommit(db)) sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
  }

  int userVersion() {
    sqlite3_stmt* stmt = prepare("PRAGMA user_version");
    const int version = row(stmt, "read schema version") ? sqlite3_column_int(stmt, 0) : 0;
    sqlite3_reset(stmt);
    return version;
  }

  void migrate(int target) {
    const int version = userVersion();
    if (version > kSchemaVersion)
      throw StorageError(name + ": database schema version " + std::to_string(version) +
                         " is newer than this armcapd (" + std::to_string(kSchemaVersion) +
                         "): upgrade armcapd");
    if (version >= target) return;
    // A step that rebuilds a table (SQLite's way to change a column's definition) drops the
    // old one: with foreign keys on, that DROP would delete every row referring to it. Off
    // for the steps (it cannot change inside a transaction), checked before each commits.
    exec("PRAGMA foreign_keys=OFF", "configure");
    for (int v = version; v < target; ++v) {
      // Each step and its version bump commit together: a kill mid-migration leaves v.
      const std::string sql = std::string("BEGIN IMMEDIATE;") + kMigrations[v] +
                              "PRAGMA user_version = " + std::to_string(v + 1) + ";";
      std::string problem;
      char* message = nullptr;
      if (sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
        problem = message ? message : "?";
        sqlite3_free(message);
      } else if (sqlite3_exec(db, "PRAGMA foreign_key_check", foundRow, &problem, nullptr) !=
                     SQLITE_OK ||
                 !problem.empty()) {
        problem = "a row refers to one that does not exist (" + problem + ")";
      } else if (sqlite3_exec(db, "COMMIT", nullptr, nullptr, &message) != SQLITE_OK) {
        problem = message ? message : "?";
        sqlite3_free(message);
      }
      if (!problem.empty()) {
        sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
        sqlite3_exec(db, "PRAGMA foreign_keys=ON", nullptr, nullptr, nullptr);
        throw StorageError(name + ": migrate schema to version " + std::to_string(v + 1) + ": " +
                           problem);
      }
    }
    exec("PRAGMA foreign_keys=ON", "configure");
  }

  // sqlite3_exec callback: names the first row's table in *cls (a foreign_key_check hit).
  static int foundRow(void* cls, int columns, char** values, char**) {
    auto& found = *static_cast<std::string*>(cls);
    if (found.empty()) found = columns > 0 && values[0] ? values[0] : "?";
    return 0;
  }

  // Before a byte of the file changes (WAL mode rewrites the header, migrations add tables):
  // a newer schema, or another application's tables at user_version 0, is not ours to touch.
  // Random bytes fail here too, with SQLite's "file is not a database".
  void refuseForeignOrNewer() {
    const int version = userVersion();
    if (version > kSchemaVersion)
      throw StorageError(name + ": database schema version " + std::to_string(version) +
                         " is newer than this armcapd (" + std::to_string(kSchemaVersion) +
                         "): upgrade armcapd");
    if (version != 0) return;
    sqlite3_stmt* stmt =
        prepare("SELECT name FROM sqlite_master WHERE name NOT LIKE 'sqlite_%' LIMIT 1");
    const std::string table = row(stmt, "inspect tables")
                                  ? reinterpret_cast<const char*>(sqlite3_column_text(stmt, 0))
                                  : "";
    sqlite3_reset(stmt);
    if (!table.empty())
      throw StorageError(name + ": not an armcap database (schema version 0 with a table \"" +
                         table + "\" of another application): left untouched");
  }

  void open(const std::string& path, int targetVersion) {
    name = path;
    if (sqlite3_open_v2(path.c_str(), &db,
                        SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
                        nullptr) != SQLITE_OK)
      fail("open");
    sqlite3_busy_timeout(db, 5000);
    refuseForeignOrNewer();
    // WAL: the API reads while the writer commits; synchronous=NORMAL in WAL mode keeps every
    // committed transaction across a process kill (only power loss may lose the last ones).
    sqlite3_stmt* stmt = prepare("PRAGMA journal_mode=WAL");
    const std::string mode = row(stmt, "set WAL mode")
                                 ? reinterpret_cast<const char*>(sqlite3_column_text(stmt, 0))
                                 : "";
    sqlite3_reset(stmt);
    if (mode != "wal") throw StorageError(name + ": cannot switch to WAL mode (got " + mode + ")");
    exec("PRAGMA synchronous=NORMAL; PRAGMA foreign_keys=ON;", "configure");
    migrate(targetVersion);
  }

  ~Impl() {
    for (auto& [sql, stmt] : statements) sqlite3_finalize(stmt);
    if (db) sqlite3_close_v2(db);
  }
};

namespace {

void bindReal(sqlite3_stmt* stmt, int index, double value) {
  if (std::isnan(value))
    sqlite3_bind_null(stmt, index);  // NaN = missing; SQL NULL
  else
    sqlite3_bind_double(stmt, index, value);
}

double columnReal(sqlite3_stmt* stmt, int index) {
  return sqlite3_column_type(stmt, index) == SQLITE_NULL ? kMissing
                                                         : sqlite3_column_double(stmt, index);
}

std::string columnText(sqlite3_stmt* stmt, int index) {
  const unsigned char* text = sqlite3_column_text(stmt, index);
  return text ? reinterpret_cast<const char*>(text) : "";
}

void bindText(sqlite3_stmt* stmt, int index, const std::string& text) {
  sqlite3_bind_text(stmt, index, text.data(), static_cast<int>(text.size()), SQLITE_TRANSIENT);
}

// One row of the samples table (SELECT *: session id first, then the columns in order).
SampleRow readSample(sqlite3_stmt* stmt) {
  SampleRow r;
  int i = 1;
  r.frameNumber = sqlite3_column_int64(stmt, i++);
  r.deviceTime_s = sqlite3_column_double(stmt, i++);
  r.hostTime_s = sqlite3_column_double(stmt, i++);
  for (MarkerObservation& m : r.markers) {
    m.u_px = columnReal(stmt, i++);
    m.v_px = columnReal(stmt, i++);
    m.position_m.x = columnReal(stmt, i++);
    m.position_m.y = columnReal(stmt, i++);
    m.position_m.z = columnReal(stmt, i++);
    m.state = sqlite3_column_int(stmt, i++);
  }
  if (sqlite3_column_type(stmt, i) != SQLITE_NULL) {
    std::array<double, 4> truth;
    for (int j = 0; j < 4; ++j) truth[j] = columnReal(stmt, i + j);
    r.truthDeg = truth;
  }
  return r;
}

// A subject's seven columns in table order (name .. sex) as parameters 1-7: addSubject()
// inserts them, findOrAddSubject() matches them.
void bindSubject(sqlite3_stmt* stmt, const SubjectRow& s) {
  bindText(stmt, 1, s.name);
  bindText(stmt, 2, s.side);
  sqlite3_bind_double(stmt, 3, s.upperArmLength_m);
  sqlite3_bind_double(stmt, 4, s.forearmLength_m);
  sqlite3_bind_double(stmt, 5, s.height_m);
  sqlite3_bind_double(stmt, 6, s.mass_kg);
  bindText(stmt, 7, s.sex);
}

int64_t columnInt64(sqlite3_stmt* stmt) { return sqlite3_column_int64(stmt, 0); }

// (time, four angles): the stored angles and the simulator's truth alike.
AngleRow readAngleRow(sqlite3_stmt* stmt) {
  AngleRow r;
  r.time_s = sqlite3_column_double(stmt, 0);
  for (int j = 0; j < 4; ++j) r.anglesDeg[j] = columnReal(stmt, 1 + j);
  return r;
}

}  // namespace

Storage::Storage(const std::string& path) : impl_(std::make_unique<Impl>()) {
  impl_->open(path, kSchemaVersion);
}

Storage::~Storage() = default;

int Storage::currentSchemaVersion() { return kSchemaVersion; }
int Storage::schemaVersion() { return impl_->userVersion(); }

void Storage::createAtVersion(const std::string& path, int version, const std::string& sql) {
  Impl impl;
  impl.open(path, std::min(version, kSchemaVersion));
  if (version > kSchemaVersion)
    impl.exec(("PRAGMA user_version = " + std::to_string(version)).c_str(), "set version");
  if (!sql.empty()) impl.exec(sql.c_str(), "test SQL");
}

std::string Storage::integrityCheck() {
  sqlite3_stmt* stmt = impl_->prepare("PRAGMA integrity_check");
  std::string result = impl_->row(stmt, "integrity check") ? columnText(stmt, 0) : "no answer";
  sqlite3_reset(stmt);
  return result;
}

int64_t Storage::addSubject(const SubjectRow& s) {
  sqlite3_stmt* stmt = impl_->prepare(
      "INSERT INTO subjects(name, side, upper_arm_length_m, forearm_length_m, height_m, mass_kg,"
      " sex, created_at) VALUES(?,?,?,?,?,?,?,?)");
  bindSubject(stmt, s);
  bindText(stmt, 8, isoUtc(nowUnix()));
  impl_->run(stmt, "add subject");
  return sqlite3_last_insert_rowid(impl_->db);
}

std::optional<SubjectRow> Storage::subject(int64_t id) {
  sqlite3_stmt* stmt = impl_->prepare(
      "SELECT id, name, side, upper_arm_length_m, forearm_length_m, height_m, mass_kg, sex"
      " FROM subjects WHERE id = ?");
  sqlite3_bind_int64(stmt, 1, id);
  std::optional<SubjectRow> out;
  if (impl_->row(stmt, "read subject")) {
    SubjectRow s;
    s.id = sqlite3_column_int64(stmt, 0);
    s.name = columnText(stmt, 1);
    s.side = columnText(stmt, 2);
    s.upperArmLength_m = sqlite3_column_double(stmt, 3);
    s.forearmLength_m = sqlite3_column_double(stmt, 4);
    s.height_m = sqlite3_column_double(stmt, 5);
    s.mass_kg = sqlite3_column_double(stmt, 6);
    s.sex = columnText(stmt, 7);
    out = s;
  }
  sqlite3_reset(stmt);
  return out;
}

void Storage::setSetting(const std::string& key, const std::string& value) {
  sqlite3_stmt* stmt = impl_->prepare(
      "INSERT INTO settings(key, value) VALUES(?, ?) ON CONFLICT(key) DO UPDATE SET value = "
      "excluded.value");
  bindText(stmt, 1, key);
  bindText(stmt, 2, value);
  impl_->run(stmt, "write setting");
}

std::string Storage::databaseId() { return setting("database_id").value_or(""); }

std::optional<std::string> Storage::setting(const std::string& key) {
  sqlite3_stmt* stmt = impl_->prepare("SELECT value FROM settings WHERE key = ?");
  bindText(stmt, 1, key);
  std::optional<std::string> out;
  if (impl_->row(stmt, "read setting")) out = columnText(stmt, 0);
  sqlite3_reset(stmt);
  return out;
}

int64_t Storage::createSession(int64_t subjectId, const std::string& camera, double startedUnix_s) {
  sqlite3_stmt* stmt = impl_->prepare(
      "INSERT INTO sessions(subject_id, state, started_at, started_unix, camera)"
      " VALUES(?, 'recording', ?, ?, ?)");
  if (subjectId > 0)
    sqlite3_bind_int64(stmt, 1, subjectId);
  else
    sqlite3_bind_null(stmt, 1);
  bindText(stmt, 2, isoUtc(startedUnix_s));
  sqlite3_bind_double(stmt, 3, startedUnix_s);
  bindText(stmt, 4, camera);
  impl_->run(stmt, "create session");
  return sqlite3_last_insert_rowid(impl_->db);
}

namespace {
// Duration from the stored samples' device clock; the session row keeps it for listings.
constexpr const char* kUpdateDuration =
    "UPDATE sessions SET duration_s = coalesce((SELECT max(device_time_s) - min(device_time_s)"
    " FROM samples WHERE session_id = ?1), 0) WHERE id = ?1";
}  // namespace

void Storage::finishSession(int64_t id, EndReason reason, bool cutShort) {
  impl_->transaction(
      [&] {
        sqlite3_stmt* duration = impl_->prepare(kUpdateDuration);
        sqlite3_bind_int64(duration, 1, id);
        impl_->run(duration, "finish session");
        sqlite3_stmt* stmt = impl_->prepare(
            "UPDATE sessions SET state = 'queued', end_reason = ?, cut_short = ? WHERE id = ?");
        bindText(stmt, 1, endReasonName(reason));
        sqlite3_bind_int(stmt, 2, cutShort ? 1 : 0);
        sqlite3_bind_int64(stmt, 3, id);
        impl_->run(stmt, "finish session");
      },
      "finish session");
}

void Storage::setSessionState(int64_t id, SessionState state, const std::string& error) {
  sqlite3_stmt* stmt = impl_->prepare("UPDATE sessions SET state = ?, error = ? WHERE id = ?");
  bindText(stmt, 1, sessionStateName(state));
  bindText(stmt, 2, error);
  sqlite3_bind_int64(stmt, 3, id);
  impl_->run(stmt, "set session state");
}

void Storage::setBodyFromCamera(int64_t id, const std::array<double, 9>& rotation) {
  std::string text;
  for (double v : rotation) {
    char number[32];
    std::snprintf(number, sizeof number, "%.17g", v);
    text += (text.empty() ? "" : " ") + std::string(number);
  }
  sqlite3_stmt* stmt = impl_->prepare("UPDATE sessions SET body_from_camera = ? WHERE id = ?");
  bindText(stmt, 1, text);
  sqlite3_bind_int64(stmt, 2, id);
  impl_->run(stmt, "set body_from_camera");
}

void Storage::setSessionMounting(int64_t id, const std::string& mountingJson) {
  sqlite3_stmt* stmt = impl_->prepare("UPDATE sessions SET mounting = ? WHERE id = ?");
  bindText(stmt, 1, mountingJson);
  sqlite3_bind_int64(stmt, 2, id);
  impl_->run(stmt, "set session mounting");
}

int64_t Storage::findOrAddSubject(const SubjectRow& s) {
  sqlite3_stmt* stmt = impl_->prepare(
      "SELECT id FROM subjects WHERE name = ? AND side = ? AND upper_arm_length_m = ? AND"
      " forearm_length_m = ? AND height_m = ? AND mass_kg = ? AND sex = ? ORDER BY id LIMIT 1");
  bindSubject(stmt, s);
  const int64_t found = impl_->firstRow(stmt, "find subject", columnInt64).value_or(0);
  return found != 0 ? found : addSubject(s);
}

void Storage::setRecordingPath(int64_t id, const std::string& path) {
  sqlite3_stmt* stmt = impl_->prepare("UPDATE sessions SET recording_path = ? WHERE id = ?");
  bindText(stmt, 1, path);
  sqlite3_bind_int64(stmt, 2, id);
  impl_->run(stmt, "set recording path");
}

namespace {
constexpr const char* kSessionColumns =
    "SELECT id, coalesce(subject_id, 0), state, started_at, started_unix, duration_s,"
    " end_reason, cut_short, camera, recording_path, error, body_from_camera,"
    " coalesce((SELECT sample_count FROM hub_holds WHERE session_id = sessions.id"
    "           AND samples_removed_at IS NOT NULL),"
    "          (SELECT count(*) FROM samples WHERE session_id = sessions.id)),"
    " uid, mounting, change_number,"
    " EXISTS(SELECT 1 FROM hub_holds WHERE session_id = sessions.id AND samples_removed_at IS NOT NULL)"
    " FROM sessions ";

SessionInfo readSession(sqlite3_stmt* stmt) {
  SessionInfo s;
  s.id = sqlite3_column_int64(stmt, 0);
  s.subjectId = sqlite3_column_int64(stmt, 1);
  s.state = parseSessionState(columnText(stmt, 2));
  s.startedAt = columnText(stmt, 3);
  s.startedUnix_s = sqlite3_column_double(stmt, 4);
  s.duration_s = sqlite3_column_double(stmt, 5);
  s.endReason = parseEndReason(columnText(stmt, 6));
  s.cutShort = sqlite3_column_int(stmt, 7) != 0;
  s.camera = columnText(stmt, 8);
  s.recordingPath = columnText(stmt, 9);
  s.error = columnText(stmt, 10);
  const std::string rotation = columnText(stmt, 11);
  if (!rotation.empty()) {
    std::array<double, 9> r{};
    const char* p = rotation.c_str();
    bool ok = true;
    for (double& v : r) {
      char* end = nullptr;
      v = std::strtod(p, &end);
      ok = ok && end != p;
      p = end;
    }
    if (ok) s.bodyFromCamera = r;
  }
  s.sampleCount = sqlite3_column_int64(stmt, 12);
  s.uid = columnText(stmt, 13);
  s.mounting = columnText(stmt, 14);
  s.changeNumber = sqlite3_column_int64(stmt, 15);
  s.samplesRemoved = sqlite3_column_int(stmt, 16) != 0;
  return s;
}

// The sessions retention may strip (sessionsHeldByHub), as a condition on `sessions`.
constexpr const char* kHeldByHub =
    " state = 'done' AND started_unix < ? AND EXISTS(SELECT 1 FROM hub_holds h"
    "   WHERE h.session_id = sessions.id AND h.samples_removed_at IS NULL"
    "   AND h.sample_count = (SELECT count(*) FROM samples WHERE session_id = sessions.id))";
}  // namespace

const char* heldAcknowledgementText(HeldAcknowledgement outcome) {
  switch (outcome) {
    case HeldAcknowledgement::Recorded:
      return "recorded";
    case HeldAcknowledgement::NoSuchSession:
      return "no session has this uid";
    case HeldAcknowledgement::StillRecording:
      return "the session is still recording";
    case HeldAcknowledgement::SampleCountDiffers:
      return "the kiosk has another number of samples";
  }
  return "?";
}

HeldAcknowledgement Storage::acknowledgeHeld(const std::string& uid, int64_t samplesHeld,
                                             double nowUnix_s) {
  HeldAcknowledgement outcome = HeldAcknowledgement::Recorded;
  impl_->transaction(
      [&] {
        static const std::string sql = std::string(kSessionColumns) + "WHERE uid = ?";
        sqlite3_stmt* find = impl_->prepare(sql.c_str());
        bindText(find, 1, uid);
        const auto session = impl_->firstRow(find, "read session", readSession);
        if (!session) {
          outcome = HeldAcknowledgement::NoSuchSession;
        } else if (session->state == SessionState::Recording) {
          outcome = HeldAcknowledgement::StillRecording;
        } else if (session->sampleCount != samplesHeld) {
          outcome = HeldAcknowledgement::SampleCountDiffers;
        } else {
          sqlite3_stmt* stmt = impl_->prepare(
              "INSERT INTO hub_holds(session_id, sample_count, acknowledged_at) VALUES(?,?,?)"
              " ON CONFLICT(session_id) DO UPDATE SET acknowledged_at = excluded.acknowledged_at");
          sqlite3_bind_int64(stmt, 1, session->id);
          sqlite3_bind_int64(stmt, 2, samplesHeld);
          bindText(stmt, 3, isoUtc(nowUnix_s));
          impl_->run(stmt, "record the hub's acknowledgement");
        }
      },
      "record the hub's acknowledgement");
  return outcome;
}

std::vector<SessionInfo> Storage::sessionsHeldByHub(double startedBeforeUnix_s) {
  static const std::string sql =
      std::string(kSessionColumns) + "WHERE" + kHeldByHub + " ORDER BY started_unix";
  sqlite3_stmt* stmt = impl_->prepare(sql.c_str());
  sqlite3_bind_double(stmt, 1, startedBeforeUnix_s);
  return impl_->allRows(stmt, "list sessions the hub holds", readSession);
}

bool Storage::removeHeldSamples(int64_t id, double startedBeforeUnix_s, double nowUnix_s) {
  bool removed = false;
  impl_->transaction(
      [&] {
        static const std::string sql =
            std::string("SELECT count(*) FROM sessions WHERE id = ? AND") + kHeldByHub;
        sqlite3_stmt* check = impl_->prepareWith(sql.c_str(), id);
        sqlite3_bind_double(check, 2, startedBeforeUnix_s);
        if (impl_->firstRow(check, "check retention", columnInt64).value_or(0) == 0) return;
        // report.json and metrics.json stay: the session's views are built from them.
        for (const char* remove : {"DELETE FROM samples WHERE session_id = ?",
                                   "DELETE FROM result_files WHERE session_id = ? AND name IN"
                                   " ('angles.csv', 'angles.mot', 'markers.trc')"})
          impl_->run(impl_->prepareWith(remove, id), "remove samples the hub holds");
        sqlite3_stmt* mark =
            impl_->prepare("UPDATE hub_holds SET samples_removed_at = ? WHERE session_id = ?");
        bindText(mark, 1, isoUtc(nowUnix_s));
        sqlite3_bind_int64(mark, 2, id);
        impl_->run(mark, "remove samples the hub holds");
        removed = true;
      },
      "remove samples the hub holds");
  return removed;
}

std::optional<SessionInfo> Storage::session(int64_t id) {
  static const std::string sql = std::string(kSessionColumns) + "WHERE id = ?";
  return impl_->firstRow(impl_->prepareWith(sql.c_str(), id), "read session", readSession);
}

std::vector<SessionInfo> Storage::sessions(double sinceUnix_s, int limit) {
  static const std::string sql =
      std::string(kSessionColumns) + "WHERE started_unix >= ? ORDER BY id DESC LIMIT ?";
  sqlite3_stmt* stmt = impl_->prepare(sql.c_str());
  sqlite3_bind_double(stmt, 1, sinceUnix_s);
  sqlite3_bind_int(stmt, 2, limit);
  return impl_->allRows(stmt, "list sessions", readSession);
}

std::vector<SessionInfo> Storage::sessionsChangedAfter(int64_t changeNumber, int limit) {
  static const std::string sql = std::string(kSessionColumns) +
                                 "WHERE change_number > ? ORDER BY change_number LIMIT ?";
  sqlite3_stmt* stmt = impl_->prepare(sql.c_str());
  sqlite3_bind_int64(stmt, 1, changeNumber);
  sqlite3_bind_int(stmt, 2, limit);
  return impl_->allRows(stmt, "list changed sessions", readSession);
}

bool Storage::deleteSession(int64_t id) {
  sqlite3_stmt* stmt = impl_->prepare("DELETE FROM sessions WHERE id = ?");
  sqlite3_bind_int64(stmt, 1, id);
  impl_->run(stmt, "delete session");
  return sqlite3_changes(impl_->db) > 0;
}

void Storage::insertSamples(int64_t sessionId, const std::vector<SampleRow>& rows) {
  if (rows.empty()) return;
  impl_->transaction(
      [&] {
        sqlite3_stmt* stmt = impl_->prepare(
            "INSERT OR REPLACE INTO samples VALUES(?,?,?,?, ?,?,?,?,?,?, ?,?,?,?,?,?,"
            " ?,?,?,?,?,?, ?,?,?,?)");
        for (const SampleRow& r : rows) {
          sqlite3_reset(stmt);
          sqlite3_clear_bindings(stmt);
          int i = 1;
          sqlite3_bind_int64(stmt, i++, sessionId);
          sqlite3_bind_int64(stmt, i++, r.frameNumber);
          sqlite3_bind_double(stmt, i++, r.deviceTime_s);
          sqlite3_bind_double(stmt, i++, r.hostTime_s);
          for (const MarkerObservation& m : r.markers) {
            bindReal(stmt, i++, m.u_px);
            bindReal(stmt, i++, m.v_px);
            bindReal(stmt, i++, m.position_m.x);
            bindReal(stmt, i++, m.position_m.y);
            bindReal(stmt, i++, m.position_m.z);
            sqlite3_bind_int(stmt, i++, m.state);
          }
          for (int j = 0; j < 4; ++j) bindReal(stmt, i++, r.truthDeg ? (*r.truthDeg)[j] : kMissing);
          impl_->run(stmt, "insert samples");
        }
      },
      "insert samples");
}

std::vector<SampleRow> Storage::samples(int64_t sessionId) {
  return impl_->allRows(
      impl_->prepareWith("SELECT * FROM samples WHERE session_id = ? ORDER BY frame", sessionId),
      "read samples", readSample);
}

std::vector<SampleRow> Storage::samplesAfter(int64_t sessionId, int64_t afterFrame, int limit) {
  sqlite3_stmt* stmt = impl_->prepareWith(
      "SELECT * FROM samples WHERE session_id = ? AND frame > ? ORDER BY frame LIMIT ?", sessionId);
  sqlite3_bind_int64(stmt, 2, afterFrame);
  sqlite3_bind_int(stmt, 3, limit);
  return impl_->allRows(stmt, "read samples", readSample);
}

int64_t Storage::sampleCount(int64_t sessionId) {
  sqlite3_stmt* stmt =
      impl_->prepareWith("SELECT count(*) FROM samples WHERE session_id = ?", sessionId);
  return impl_->firstRow(stmt, "count samples", columnInt64).value_or(0);
}

void Storage::Impl::storeMetrics(int64_t sessionId, const SessionMetricsRow& m) {
  sqlite3_stmt* summary = prepare("INSERT INTO session_metrics VALUES(?,?,?,?,?)");
  sqlite3_bind_int64(summary, 1, sessionId);
  bindText(summary, 2, m.status);
  sqlite3_bind_double(summary, 3, m.reliableFraction);
  sqlite3_bind_int(summary, 4, m.movements);
  sqlite3_bind_int(summary, 5, m.measuredMovements);
  run(summary, "store session metrics");
  sqlite3_stmt* measure = prepare("INSERT INTO movement_measures VALUES(?,?,?,?)");
  auto storeMeasures = [&](int movement, const std::vector<std::pair<std::string, double>>& values) {
    for (const auto& [measureName, value] : values) {
      sqlite3_reset(measure);
      sqlite3_bind_int64(measure, 1, sessionId);
      sqlite3_bind_int(measure, 2, movement);
      bindText(measure, 3, measureName);
      bindReal(measure, 4, value);
      run(measure, "store movement measures");
    }
  };
  sqlite3_stmt* summaryMeasure = prepare("INSERT INTO session_measures VALUES(?,?,?,?,?)");
  for (const SessionMetricsRow::Summary& v : m.measures) {
    sqlite3_reset(summaryMeasure);
    sqlite3_bind_int64(summaryMeasure, 1, sessionId);
    bindText(summaryMeasure, 2, v.measure);
    bindReal(summaryMeasure, 3, v.median);
    bindReal(summaryMeasure, 4, v.smallestRealDifference);
    sqlite3_bind_int(summaryMeasure, 5, v.movements);
    run(summaryMeasure, "store session measures");
  }
  sqlite3_stmt* movement = prepare("INSERT INTO movements VALUES(?,?,?,?,?)");
  for (const MovementRow& mv : m.movementRows) {
    sqlite3_reset(movement);
    sqlite3_bind_int64(movement, 1, sessionId);
    sqlite3_bind_int(movement, 2, mv.index);
    sqlite3_bind_double(movement, 3, mv.start_s);
    sqlite3_bind_double(movement, 4, mv.end_s);
    bindText(movement, 5, mv.status);
    run(movement, "store movements");
    storeMeasures(mv.index, mv.measures);
  }
}

namespace {
double columnRealOrNaN(sqlite3_stmt* stmt, int column) {
  return sqlite3_column_type(stmt, column) == SQLITE_NULL ? kMissing
                                                          : sqlite3_column_double(stmt, column);
}
}  // namespace

void Storage::storeResult(int64_t sessionId, const SessionResult& result) {
  impl_->transaction(
      [&] {
        for (const char* sql : {"DELETE FROM angles WHERE session_id = ?",
                                "DELETE FROM joint_summary WHERE session_id = ?",
                                "DELETE FROM session_metrics WHERE session_id = ?",
                                "DELETE FROM session_measures WHERE session_id = ?",
                                "DELETE FROM movements WHERE session_id = ?",
                                "DELETE FROM movement_measures WHERE session_id = ?",
                                "DELETE FROM reports WHERE session_id = ?",
                                "DELETE FROM result_files WHERE session_id = ?"}) {
          sqlite3_stmt* stmt = impl_->prepare(sql);
          sqlite3_bind_int64(stmt, 1, sessionId);
          impl_->run(stmt, "replace result");
        }
        sqlite3_stmt* angle = impl_->prepare("INSERT INTO angles VALUES(?,?,?,?,?,?,?)");
        for (size_t k = 0; k < result.angles.size(); ++k) {
          sqlite3_reset(angle);
          sqlite3_bind_int64(angle, 1, sessionId);
          sqlite3_bind_int64(angle, 2, static_cast<int64_t>(k));
          sqlite3_bind_double(angle, 3, result.angles[k].time_s);
          for (int j = 0; j < 4; ++j) bindReal(angle, 4 + j, result.angles[k].anglesDeg[j]);
          impl_->run(angle, "store angles");
        }
        sqlite3_stmt* joint = impl_->prepare("INSERT INTO joint_summary VALUES(?,?,?,?,?,?)");
        for (const JointSummary& s : result.summary) {
          sqlite3_reset(joint);
          sqlite3_bind_int64(joint, 1, sessionId);
          bindText(joint, 2, s.joint);
          sqlite3_bind_double(joint, 3, s.min_deg);
          sqlite3_bind_double(joint, 4, s.max_deg);
          sqlite3_bind_double(joint, 5, s.range_deg);
          bindReal(joint, 6, s.peakVelocity_degps);
          impl_->run(joint, "store joint summary");
        }
        if (result.metrics) impl_->storeMetrics(sessionId, *result.metrics);
        sqlite3_stmt* report = impl_->prepare("INSERT INTO reports VALUES(?,?,?)");
        sqlite3_bind_int64(report, 1, sessionId);
        bindText(report, 2, result.reportJson);
        bindText(report, 3, isoUtc(nowUnix()));
        impl_->run(report, "store report");
        sqlite3_stmt* file = impl_->prepare("INSERT INTO result_files VALUES(?,?,?)");
        for (const auto& [fileName, content] : result.files) {
          sqlite3_reset(file);
          sqlite3_bind_int64(file, 1, sessionId);
          bindText(file, 2, fileName);
          sqlite3_bind_blob(file, 3, content.data(), static_cast<int>(content.size()),
                            SQLITE_TRANSIENT);
          impl_->run(file, "store result files");
        }
      },
      "store result");
}

std::vector<AngleRow> Storage::angles(int64_t sessionId) {
  sqlite3_stmt* stmt = impl_->prepareWith(
      "SELECT time_s, shoulder_flexion_deg, shoulder_abduction_deg, shoulder_rotation_deg,"
      " elbow_flexion_deg FROM angles WHERE session_id = ? ORDER BY sample",
      sessionId);
  return impl_->allRows(stmt, "read angles", readAngleRow);
}

std::vector<AngleRow> Storage::truthAngles(int64_t sessionId) {
  sqlite3_stmt* stmt = impl_->prepareWith(
      "SELECT device_time_s, truth0_deg, truth1_deg, truth2_deg, truth3_deg FROM samples"
      " WHERE session_id = ? AND truth0_deg IS NOT NULL ORDER BY frame",
      sessionId);
  return impl_->allRows(stmt, "read truth", readAngleRow);
}

std::vector<JointSummary> Storage::jointSummary(int64_t sessionId) {
  sqlite3_stmt* stmt = impl_->prepareWith(
      "SELECT joint, min_deg, max_deg, range_deg, peak_velocity_deg_s FROM joint_summary"
      " WHERE session_id = ?",
      sessionId);
  const std::vector<JointSummary> out =
      impl_->allRows(stmt, "read joint summary", [](sqlite3_stmt* r) {
        return JointSummary{columnText(r, 0), sqlite3_column_double(r, 1),
                            sqlite3_column_double(r, 2), sqlite3_column_double(r, 3),
                            columnRealOrNaN(r, 4)};
      });
  // In algo/kinematics.md order rather than alphabetical.
  std::vector<JointSummary> ordered;
  for (const char* name : algo::kJointNames)
    for (const JointSummary& s : out)
      if (s.joint == name) ordered.push_back(s);
  for (const JointSummary& s : out) {
    bool known = false;
    for (const char* name : algo::kJointNames) known = known || s.joint == name;
    if (!known) ordered.push_back(s);
  }
  return ordered;
}

namespace {
SessionMetricsRow readMetricsSummary(sqlite3_stmt* r, int first) {
  SessionMetricsRow m;
  m.status = columnText(r, first);
  m.reliableFraction = sqlite3_column_double(r, first + 1);
  m.movements = sqlite3_column_int(r, first + 2);
  m.measuredMovements = sqlite3_column_int(r, first + 3);
  return m;
}
}  // namespace

std::optional<SessionMetricsRow> Storage::sessionMetrics(int64_t sessionId) {
  std::optional<SessionMetricsRow> m = impl_->firstRow(
      impl_->prepareWith("SELECT status, reliable_fraction, movements, measured_movements"
                         " FROM session_metrics WHERE session_id = ?",
                         sessionId),
      "read session metrics", [](sqlite3_stmt* r) { return readMetricsSummary(r, 0); });
  if (!m) return m;
  m->measures = impl_->allRows(
      impl_->prepareWith("SELECT measure, median, smallest_real_difference, movements"
                         " FROM session_measures WHERE session_id = ? ORDER BY measure",
                         sessionId),
      "read session measures", [](sqlite3_stmt* r) {
        return SessionMetricsRow::Summary{columnText(r, 0), columnRealOrNaN(r, 1),
                                          columnRealOrNaN(r, 2), sqlite3_column_int(r, 3)};
      });
  m->movementRows = impl_->allRows(
      impl_->prepareWith("SELECT movement, start_s, end_s, status FROM movements"
                         " WHERE session_id = ? ORDER BY movement",
                         sessionId),
      "read movements", [](sqlite3_stmt* r) {
        MovementRow mv;
        mv.index = sqlite3_column_int(r, 0);
        mv.start_s = sqlite3_column_double(r, 1);
        mv.end_s = sqlite3_column_double(r, 2);
        mv.status = columnText(r, 3);
        return mv;
      });
  sqlite3_stmt* measures = impl_->prepareWith(
      "SELECT movement, measure, value FROM movement_measures WHERE session_id = ?"
      " ORDER BY movement, measure",
      sessionId);
  while (impl_->row(measures, "read movement measures")) {
    const int movement = sqlite3_column_int(measures, 0);
    std::pair<std::string, double> value{columnText(measures, 1), columnRealOrNaN(measures, 2)};
    for (MovementRow& mv : m->movementRows)
      if (mv.index == movement) mv.measures.push_back(value);
  }
  sqlite3_reset(measures);
  return m;
}

std::vector<ProgressRow> Storage::progress(double sinceUnix_s, double untilUnix_s) {
  static const std::string sql =
      std::string(kSessionColumns) +
      "JOIN session_metrics ON session_metrics.session_id = sessions.id"
      " WHERE started_unix >= ? AND started_unix < ? ORDER BY started_unix, id";
  // kSessionColumns selects the session's columns only: read the summary separately.
  sqlite3_stmt* stmt = impl_->prepare(sql.c_str());
  sqlite3_bind_double(stmt, 1, sinceUnix_s);
  sqlite3_bind_double(stmt, 2, untilUnix_s);
  const std::vector<SessionInfo> sessions = impl_->allRows(stmt, "list progress", readSession);
  std::vector<ProgressRow> out;
  for (const SessionInfo& s : sessions) {
    std::optional<SessionMetricsRow> m = sessionMetrics(s.id);
    if (!m) continue;
    m->movementRows.clear();
    out.push_back({s, *m});
  }
  return out;
}

std::optional<std::string> Storage::resultFile(int64_t sessionId, const std::string& fileName) {
  sqlite3_stmt* stmt =
      impl_->prepare("SELECT content FROM result_files WHERE session_id = ? AND name = ?");
  sqlite3_bind_int64(stmt, 1, sessionId);
  bindText(stmt, 2, fileName);
  std::optional<std::string> out;
  if (impl_->row(stmt, "read result file")) {
    const void* data = sqlite3_column_blob(stmt, 0);
    const int size = sqlite3_column_bytes(stmt, 0);
    out = std::string(static_cast<const char*>(data), static_cast<size_t>(size));
  }
  sqlite3_reset(stmt);
  return out;
}

int64_t Storage::enqueueJob(int64_t sessionId) {
  int64_t id = 0;
  impl_->transaction(
      [&] {
        sqlite3_stmt* existing = impl_->prepare(
            "SELECT id FROM jobs WHERE session_id = ? AND state IN ('queued', 'running')");
        sqlite3_bind_int64(existing, 1, sessionId);
        if (impl_->row(existing, "enqueue job")) id = sqlite3_column_int64(existing, 0);
        sqlite3_reset(existing);
        if (id != 0) return;
        const std::string now = isoUtc(nowUnix());
        sqlite3_stmt* stmt = impl_->prepare(
            "INSERT INTO jobs(session_id, state, queued_at, updated_at) VALUES(?, 'queued', ?, ?)");
        sqlite3_bind_int64(stmt, 1, sessionId);
        bindText(stmt, 2, now);
        bindText(stmt, 3, now);
        impl_->run(stmt, "enqueue job");
        id = sqlite3_last_insert_rowid(impl_->db);
      },
      "enqueue job");
  return id;
}

namespace {
constexpr const char* kJobColumns = "SELECT id, session_id, state, tries, error FROM jobs ";

JobInfo readJob(sqlite3_stmt* stmt) {
  JobInfo j;
  j.id = sqlite3_column_int64(stmt, 0);
  j.sessionId = sqlite3_column_int64(stmt, 1);
  j.state = parseJobState(columnText(stmt, 2));
  j.tries = sqlite3_column_int(stmt, 3);
  j.error = columnText(stmt, 4);
  return j;
}
}  // namespace

std::optional<JobInfo> Storage::claimNextJob() {
  std::optional<JobInfo> claimed;
  impl_->transaction(
      [&] {
        static const std::string sql =
            std::string(kJobColumns) + "WHERE state = 'queued' ORDER BY id LIMIT 1";
        sqlite3_stmt* next = impl_->prepare(sql.c_str());
        if (impl_->row(next, "claim job")) claimed = readJob(next);
        sqlite3_reset(next);
        if (!claimed) return;
        sqlite3_stmt* job = impl_->prepare(
            "UPDATE jobs SET state = 'running', tries = tries + 1, updated_at = ? WHERE id = ?");
        bindText(job, 1, isoUtc(nowUnix()));
        sqlite3_bind_int64(job, 2, claimed->id);
        impl_->run(job, "claim job");
        sqlite3_stmt* session =
            impl_->prepare("UPDATE sessions SET state = 'processing' WHERE id = ?");
        sqlite3_bind_int64(session, 1, claimed->sessionId);
        impl_->run(session, "claim job");
        claimed->state = JobState::Running;
        claimed->tries += 1;
      },
      "claim job");
  return claimed;
}

void Storage::finishJob(int64_t jobId, bool succeeded, const std::string& error, int maxTries) {
  impl_->transaction(
      [&] {
        const std::optional<JobInfo> j = job(jobId);
        if (!j) return;
        const JobState next = succeeded              ? JobState::Done
                              : j->tries >= maxTries ? JobState::Failed
                                                     : JobState::Queued;
        sqlite3_stmt* stmt =
            impl_->prepare("UPDATE jobs SET state = ?, error = ?, updated_at = ? WHERE id = ?");
        bindText(stmt, 1, jobStateName(next));
        bindText(stmt, 2, error);
        bindText(stmt, 3, isoUtc(nowUnix()));
        sqlite3_bind_int64(stmt, 4, jobId);
        impl_->run(stmt, "finish job");
        const SessionState sessionState = next == JobState::Done     ? SessionState::Done
                                          : next == JobState::Failed ? SessionState::Failed
                                                                     : SessionState::Queued;
        setSessionState(j->sessionId, sessionState, succeeded ? "" : error);
      },
      "finish job");
}

void Storage::requeueJob(int64_t jobId) {
  impl_->transaction(
      [&] {
        const std::optional<JobInfo> j = job(jobId);
        if (!j) return;
        sqlite3_stmt* stmt = impl_->prepare(
            "UPDATE jobs SET state = 'queued', tries = max(tries - 1, 0), updated_at = ?"
            " WHERE id = ?");
        bindText(stmt, 1, isoUtc(nowUnix()));
        sqlite3_bind_int64(stmt, 2, jobId);
        impl_->run(stmt, "requeue job");
        setSessionState(j->sessionId, SessionState::Queued);
      },
      "requeue job");
}

std::optional<JobInfo> Storage::job(int64_t jobId) {
  static const std::string sql = std::string(kJobColumns) + "WHERE id = ?";
  return impl_->firstRow(impl_->prepareWith(sql.c_str(), jobId), "read job", readJob);
}

std::optional<JobInfo> Storage::jobForSession(int64_t sessionId) {
  static const std::string sql =
      std::string(kJobColumns) + "WHERE session_id = ? ORDER BY id DESC LIMIT 1";
  return impl_->firstRow(impl_->prepareWith(sql.c_str(), sessionId), "read job", readJob);
}

int Storage::queueLength() {
  sqlite3_stmt* stmt =
      impl_->prepare("SELECT count(*) FROM jobs WHERE state IN ('queued', 'running')");
  return static_cast<int>(impl_->firstRow(stmt, "count jobs", columnInt64).value_or(0));
}

RecoveryReport Storage::recoverAfterCrash(int maxTries) {
  RecoveryReport report;
  impl_->transaction(
      [&] {
        // Sessions that were recording when the process died: keep what was committed.
        sqlite3_stmt* open = impl_->prepare("SELECT id FROM sessions WHERE state = 'recording'");
        const std::vector<int64_t> cut = impl_->allRows(open, "recover sessions", columnInt64);
        for (int64_t id : cut) {
          sqlite3_stmt* duration = impl_->prepare(kUpdateDuration);
          sqlite3_bind_int64(duration, 1, id);
          impl_->run(duration, "recover sessions");
          sqlite3_stmt* stmt = impl_->prepare(
              "UPDATE sessions SET state = 'interrupted', end_reason = 'interrupted',"
              " cut_short = 1 WHERE id = ?");
          sqlite3_bind_int64(stmt, 1, id);
          impl_->run(stmt, "recover sessions");
        }
        report.interruptedSessions = static_cast<int>(cut.size());
        // Jobs that were running: a try was used; give up when none are left.
        static const std::string runningSql = std::string(kJobColumns) + "WHERE state = 'running'";
        sqlite3_stmt* running = impl_->prepare(runningSql.c_str());
        const std::vector<JobInfo> jobs = impl_->allRows(running, "recover jobs", readJob);
        for (const JobInfo& j : jobs) {
          const bool failed = j.tries >= maxTries;
          const std::string reason =
              "interrupted " + std::to_string(j.tries) + " times (daemon stopped while running)";
          sqlite3_stmt* stmt =
              impl_->prepare("UPDATE jobs SET state = ?, error = ?, updated_at = ? WHERE id = ?");
          bindText(stmt, 1, failed ? "failed" : "queued");
          bindText(stmt, 2, failed ? reason : "");
          bindText(stmt, 3, isoUtc(nowUnix()));
          sqlite3_bind_int64(stmt, 4, j.id);
          impl_->run(stmt, "recover jobs");
          setSessionState(j.sessionId, failed ? SessionState::Failed : SessionState::Queued,
                          failed ? reason : "");
          (failed ? report.failedJobs : report.requeuedJobs) += 1;
        }
        // Cut sessions stay processable: queue them (after the state update above, so that
        // their state reads "interrupted" until a job claims them).
        for (int64_t id : cut) {
          const std::string now = isoUtc(nowUnix());
          sqlite3_stmt* stmt = impl_->prepare(
              "INSERT INTO jobs(session_id, state, queued_at, updated_at)"
              " SELECT ?1, 'queued', ?2, ?2 WHERE NOT EXISTS (SELECT 1 FROM jobs WHERE"
              " session_id = ?1 AND state IN ('queued', 'running'))");
          sqlite3_bind_int64(stmt, 1, id);
          bindText(stmt, 2, now);
          impl_->run(stmt, "recover sessions");
        }
      },
      "recover after crash");
  return report;
}

}  // namespace armcap::daemon
