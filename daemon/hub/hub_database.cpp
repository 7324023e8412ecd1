// armcap-hub's database over libpq (the one file that includes libpq-fe.h): parameters go as
// text (doubles with 17 significant digits, so they arrive bit for bit), bulk rows by COPY.
#include <armcap/daemon/hub/hub_database.h>

#include "hub_schema.h"

#include <libpq-fe.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace armcap::daemon {

namespace {

// The advisory-lock class of the hub (pg_advisory_lock(class, key)): migrations and per-kiosk
// pull locks live apart from any other application's on the same server.
constexpr int kLockClass = 0x41524d;  // "ARM"
constexpr int kMigrationLockKey = 0;

std::string realText(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", v);
  return text;
}

// Positional parameters of one statement, as text; nullopt is SQL NULL.
class Params {
 public:
  Params& text(const std::string& v) {
    values_.push_back(v);
    return *this;
  }
  Params& integer(int64_t v) { return text(std::to_string(v)); }
  Params& real(double v) {  // NaN and infinities: NULL (JSON has neither)
    if (std::isfinite(v)) return text(realText(v));
    return null();
  }
  Params& boolean(bool v) { return text(v ? "true" : "false"); }
  Params& orNull(const std::string& v) { return v.empty() ? null() : text(v); }
  Params& null() {
    values_.emplace_back();
    nulls_.push_back(values_.size() - 1);
    return *this;
  }
  std::vector<const char*> pointers() const {
    std::vector<const char*> out;
    for (size_t i = 0; i < values_.size(); ++i) {
      bool isNull = false;
      for (size_t n : nulls_) isNull = isNull || n == i;
      out.push_back(isNull ? nullptr : values_[i].c_str());
    }
    return out;
  }

 private:
  std::vector<std::string> values_;
  std::vector<size_t> nulls_;
};

// One COPY ... FROM STDIN text-format buffer: tab-separated fields, \N for NULL.
class CopyRows {
 public:
  CopyRows& text(const std::string& v) {
    separate();
    for (char c : v) {
      if (c == '\\') data_ += "\\\\";
      else if (c == '\t') data_ += "\\t";
      else if (c == '\n') data_ += "\\n";
      else if (c == '\r') data_ += "\\r";
      else data_ += c;
    }
    return *this;
  }
  CopyRows& integer(int64_t v) { return raw(std::to_string(v)); }
  CopyRows& real(double v) { return std::isfinite(v) ? raw(realText(v)) : raw("\\N"); }
  void endRow() {
    data_ += '\n';
    first_ = true;
  }
  const std::string& data() const { return data_; }
  bool empty() const { return data_.empty(); }

 private:
  CopyRows& raw(const std::string& v) {
    separate();
    data_ += v;
    return *this;
  }
  void separate() {
    if (!first_) data_ += '\t';
    first_ = false;
  }
  std::string data_;
  bool first_ = true;
};

// A result that frees itself.
struct Result {
  PGresult* r = nullptr;
  explicit Result(PGresult* p) : r(p) {}
  ~Result() { PQclear(r); }
  Result(Result&& other) noexcept : r(other.r) { other.r = nullptr; }
  Result(const Result&) = delete;
  Result& operator=(const Result&) = delete;
  int rows() const { return PQntuples(r); }
  bool isNull(int row, int col) const { return PQgetisnull(r, row, col) != 0; }
  std::string text(int row, int col) const { return PQgetvalue(r, row, col); }
  int64_t integer(int row, int col) const {
    return isNull(row, col) ? 0 : std::strtoll(PQgetvalue(r, row, col), nullptr, 10);
  }
  double real(int row, int col) const {
    return isNull(row, col) ? 0 : std::strtod(PQgetvalue(r, row, col), nullptr);
  }
};

}  // namespace

struct HubDatabase::Impl {
  PGconn* conn = nullptr;

  // The connection is closed whenever Impl goes, also when HubDatabase's constructor throws
  // after connecting (a newer schema, a failed migration).
  ~Impl() {
    if (conn) PQfinish(conn);
  }

  [[noreturn]] void fail(const std::string& what) const {
    std::string message = PQerrorMessage(conn);
    while (!message.empty() && (message.back() == '\n' || message.back() == ' ')) message.pop_back();
    throw HubDatabaseError("hub database: " + what + ": " + message,
                           PQstatus(conn) == CONNECTION_BAD);
  }

  Result exec(const std::string& what, const char* sql, const Params& params = Params()) {
    const std::vector<const char*> values = params.pointers();
    Result result(PQexecParams(conn, sql, static_cast<int>(values.size()), nullptr,
                               values.data(), nullptr, nullptr, 0));
    const ExecStatusType status = PQresultStatus(result.r);
    if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK) fail(what);
    return result;
  }

  // Several statements, no parameters (migrations, BEGIN/COMMIT).
  void script(const std::string& what, const char* sql) {
    Result result(PQexec(conn, sql));
    const ExecStatusType status = PQresultStatus(result.r);
    if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK) fail(what);
  }

  void copy(const std::string& what, const char* sql, const CopyRows& rows) {
    if (rows.empty()) return;
    {
      Result start(PQexec(conn, sql));
      if (PQresultStatus(start.r) != PGRES_COPY_IN) fail(what);
    }
    const std::string& data = rows.data();
    if (PQputCopyData(conn, data.data(), static_cast<int>(data.size())) != 1 ||
        PQputCopyEnd(conn, nullptr) != 1)
      fail(what);
    Result end(PQgetResult(conn));
    const bool ok = PQresultStatus(end.r) == PGRES_COMMAND_OK;
    for (PGresult* more = PQgetResult(conn); more; more = PQgetResult(conn)) PQclear(more);
    if (!ok) fail(what);
  }

  // BEGIN ... COMMIT around fn, rolled back when fn throws (a lost connection rolls back by
  // itself).
  template <typename Fn>
  void transaction(const std::string& what, Fn&& fn) {
    script(what, "BEGIN");
    try {
      fn();
      script(what, "COMMIT");
    } catch (...) {
      if (PQstatus(conn) == CONNECTION_OK) {
        Result rollback(PQexec(conn, "ROLLBACK"));
      }
      throw;
    }
  }

  int storedVersion() {
    const Result r = exec("read schema version", "SELECT max(version) FROM hub_schema");
    return static_cast<int>(r.integer(0, 0));
  }

  void migrate() {
    transaction("migrate", [&] {
      exec("lock for migration", "SELECT pg_advisory_xact_lock($1, $2)",
           Params().integer(kLockClass).integer(kMigrationLockKey));
      script("create hub_schema",
             "CREATE TABLE IF NOT EXISTS hub_schema(version integer PRIMARY KEY,"
             " applied_at timestamptz NOT NULL DEFAULT now())");
      const int version = storedVersion();
      if (version > kHubSchemaVersion)
        throw HubDatabaseError("hub database: schema version " + std::to_string(version) +
                               " is newer than this armcap-hub (" +
                               std::to_string(kHubSchemaVersion) + "): upgrade armcap-hub");
      for (int v = version; v < kHubSchemaVersion; ++v) {
        script("migrate schema to version " + std::to_string(v + 1), kHubMigrations[v]);
        exec("record schema version", "INSERT INTO hub_schema(version) VALUES($1)",
             Params().integer(v + 1));
      }
    });
  }
};

HubDatabase::HubDatabase(const std::string& connection) : impl_(std::make_unique<Impl>()) {
  impl_->conn = PQconnectdb(connection.c_str());
  if (PQstatus(impl_->conn) != CONNECTION_OK) {
    std::string message = PQerrorMessage(impl_->conn);
    while (!message.empty() && (message.back() == '\n' || message.back() == ' ')) message.pop_back();
    PQfinish(impl_->conn);
    impl_->conn = nullptr;
    throw HubDatabaseError("hub database: cannot connect: " + message, true);
  }
  impl_->script("session settings",
                "SET client_min_messages = warning; SET extra_float_digits = 1;"
                " SET TIME ZONE 'UTC'");
  impl_->migrate();
}

HubDatabase::~HubDatabase() = default;

int HubDatabase::currentSchemaVersion() { return kHubSchemaVersion; }

int HubDatabase::schemaVersion() { return impl_->storedVersion(); }

void HubDatabase::registerKiosk(const HubKiosk& kiosk) {
  impl_->exec("register kiosk " + kiosk.name,
              "INSERT INTO kiosks(name, patient, url) VALUES($1, $2, $3) ON CONFLICT(name)"
              " DO UPDATE SET patient = EXCLUDED.patient, url = EXCLUDED.url",
              Params().text(kiosk.name).text(kiosk.patient).text(kiosk.url));
}

HubKioskState HubDatabase::kioskState(const std::string& name) {
  const Result r = impl_->exec(
      "read kiosk " + name,
      "SELECT cursor, failures, coalesce(extract(epoch FROM next_attempt_at), 0),"
      " coalesce(extract(epoch FROM last_success_at), 0), last_error, database_id"
      " FROM kiosks WHERE name = $1",
      Params().text(name));
  if (r.rows() == 0) throw HubDatabaseError("hub database: no kiosk " + name);
  HubKioskState s;
  s.cursor = r.integer(0, 0);
  s.failures = static_cast<int>(r.integer(0, 1));
  s.nextAttemptUnix_s = r.real(0, 2);
  s.lastSuccessUnix_s = r.real(0, 3);
  s.lastError = r.text(0, 4);
  s.databaseId = r.text(0, 5);
  return s;
}

void HubDatabase::setKioskDatabaseId(const std::string& name, const std::string& databaseId) {
  impl_->exec("record the database of kiosk " + name,
              "UPDATE kiosks SET database_id = $2 WHERE name = $1",
              Params().text(name).text(databaseId));
}

void HubDatabase::restartKioskCursor(const std::string& name, int64_t pullId,
                                     const std::string& databaseId) {
  const std::string what = "restart the cursor of kiosk " + name;
  impl_->transaction(what, [&] {
    impl_->exec(what, "UPDATE kiosks SET cursor = 0, database_id = $2 WHERE name = $1",
                Params().text(name).text(databaseId));
    impl_->exec(what, "UPDATE pulls SET cursor_after = 0 WHERE id = $1", Params().integer(pullId));
  });
}

bool HubDatabase::tryLockKiosk(const std::string& name) {
  const Result r = impl_->exec("lock kiosk " + name,
                               "SELECT pg_try_advisory_lock($1, hashtext($2))",
                               Params().integer(kLockClass).text(name));
  return r.text(0, 0) == "t";
}

void HubDatabase::unlockKiosk(const std::string& name) {
  impl_->exec("unlock kiosk " + name, "SELECT pg_advisory_unlock($1, hashtext($2))",
              Params().integer(kLockClass).text(name));
}

int64_t HubDatabase::beginPull(const std::string& kiosk, const std::string& trigger,
                               int64_t cursorBefore) {
  const Result r = impl_->exec(
      "record pull of " + kiosk,
      "INSERT INTO pulls(kiosk, trigger, cursor_before, cursor_after) VALUES($1, $2, $3, $3)"
      " RETURNING id",
      Params().text(kiosk).text(trigger).integer(cursorBefore));
  return r.integer(0, 0);
}

void HubDatabase::finishPull(int64_t pullId, const std::string& outcome, const std::string& error,
                             double nextAttemptUnix_s) {
  impl_->transaction("finish pull " + std::to_string(pullId), [&] {
    impl_->exec("close pull record",
                "UPDATE pulls SET finished_at = now(), outcome = $2, error = $3 WHERE id = $1",
                Params().integer(pullId).text(outcome).text(error));
    if (outcome == "ok") {
      impl_->exec("record kiosk success",
                  "UPDATE kiosks SET failures = 0, last_error = '', next_attempt_at = NULL,"
                  " last_success_at = now() WHERE name = (SELECT kiosk FROM pulls WHERE id = $1)",
                  Params().integer(pullId));
    } else if (outcome == "error") {
      impl_->exec("record kiosk failure",
                  "UPDATE kiosks SET failures = failures + 1, last_error = $2,"
                  " next_attempt_at = to_timestamp($3)"
                  " WHERE name = (SELECT kiosk FROM pulls WHERE id = $1)",
                  Params().integer(pullId).text(error).real(nextAttemptUnix_s));
    }
  });
}

int HubDatabase::closeInterruptedPulls() {
  const Result r = impl_->exec(
      "close interrupted pulls",
      "UPDATE pulls SET outcome = 'interrupted', finished_at = now(),"
      " error = 'the hub process ended during the pull' WHERE outcome = 'running'"
      " AND backend_pid NOT IN (SELECT pid FROM pg_stat_activity) RETURNING id");
  return r.rows();
}

std::vector<PullRecord> HubDatabase::pulls(const std::string& kiosk, int limit) {
  const Result r = impl_->exec(
      "read pulls of " + kiosk,
      "SELECT id, kiosk, trigger, outcome, cursor_before, cursor_after, sessions_stored, error"
      " FROM pulls WHERE kiosk = $1 ORDER BY id DESC LIMIT $2",
      Params().text(kiosk).integer(limit));
  std::vector<PullRecord> out;
  for (int i = 0; i < r.rows(); ++i)
    out.push_back({r.integer(i, 0), r.text(i, 1), r.text(i, 2), r.text(i, 3), r.integer(i, 4),
                   r.integer(i, 5), static_cast<int>(r.integer(i, 6)), r.text(i, 7)});
  return out;
}

std::vector<HubKioskMetrics> HubDatabase::kioskMetrics() {
  const Result r = impl_->exec(
      "read kiosk metrics",
      "SELECT name, failures, last_success_at IS NOT NULL,"
      " coalesce(extract(epoch FROM now() - last_success_at), 0),"
      " (SELECT count(*) FROM sessions WHERE sessions.kiosk = kiosks.name),"
      " (SELECT coalesce(sum(sessions_stored), 0) FROM pulls WHERE pulls.kiosk = kiosks.name),"
      " (SELECT count(*) FROM pulls WHERE pulls.kiosk = kiosks.name AND outcome = 'error')"
      " FROM kiosks ORDER BY name");
  std::vector<HubKioskMetrics> out;
  for (int i = 0; i < r.rows(); ++i)
    out.push_back({r.text(i, 0), static_cast<int>(r.integer(i, 1)), r.text(i, 2) == "t",
                   r.real(i, 3), r.integer(i, 4), r.integer(i, 5), r.integer(i, 6)});
  return out;
}

std::optional<int64_t> HubDatabase::storedSampleCount(const std::string& uid) {
  const Result r = impl_->exec(
      "count samples of " + uid,
      "SELECT (SELECT count(*) FROM samples WHERE session_uid = $1) FROM sessions WHERE uid = $1",
      Params().text(uid));
  if (r.rows() == 0) return std::nullopt;
  return r.integer(0, 0);
}

std::optional<HubSessionExport> HubDatabase::sessionExport(const std::string& uid) {
  const std::string what = "read session " + uid;
  constexpr const char* kIsoUtc = "YYYY-MM-DD\"T\"HH24:MI:SS.MS\"Z\"";
  const Result s = impl_->exec(
      what,
      (std::string("SELECT s.uid, s.kiosk, k.patient, s.state,"
                   " to_char(s.started_at AT TIME ZONE 'UTC', '") + kIsoUtc + "'),"
       " to_char((s.started_at + coalesce(s.duration_s, 0) * interval '1 second')"
       " AT TIME ZONE 'UTC', '" + kIsoUtc + "'), coalesce(s.subject->>'side', '')"
       " FROM sessions s JOIN kiosks k ON k.name = s.kiosk WHERE s.uid = $1")
          .c_str(),
      Params().text(uid));
  if (s.rows() == 0) return std::nullopt;
  HubSessionExport out;
  out.uid = s.text(0, 0);
  out.kiosk = s.text(0, 1);
  out.patient = s.text(0, 2);
  out.state = s.text(0, 3);
  out.startedAt = s.text(0, 4);
  out.endedAt = s.text(0, 5);
  out.side = s.text(0, 6);
  auto real = [](const Result& r, int row, int col) { return r.isNull(row, col) ? kMissing : r.real(row, col); };
  const Result j = impl_->exec(
      what, "SELECT joint, min_deg, max_deg, range_deg, peak_velocity_deg_s FROM joint_summary"
            " WHERE session_uid = $1 ORDER BY joint",
      Params().text(uid));
  for (int i = 0; i < j.rows(); ++i)
    out.joints.push_back({j.text(i, 0), real(j, i, 1), real(j, i, 2), real(j, i, 3), real(j, i, 4)});
  const Result m = impl_->exec(
      what, "SELECT status, reliable_fraction, movements, measured_movements FROM session_metrics"
            " WHERE session_uid = $1",
      Params().text(uid));
  if (m.rows() == 1) {
    SessionMetricsRow metrics;
    metrics.status = m.text(0, 0);
    metrics.reliableFraction = m.real(0, 1);
    metrics.movements = static_cast<int>(m.integer(0, 2));
    metrics.measuredMovements = static_cast<int>(m.integer(0, 3));
    const Result v = impl_->exec(
        what, "SELECT measure, median, smallest_real_difference, movements FROM session_measures"
              " WHERE session_uid = $1 ORDER BY measure",
        Params().text(uid));
    for (int i = 0; i < v.rows(); ++i)
      metrics.measures.push_back(
          {v.text(i, 0), real(v, i, 1), real(v, i, 2), static_cast<int>(v.integer(i, 3))});
    out.metrics = metrics;
  }
  return out;
}

void HubDatabase::setKioskStatus(const std::string& name, const std::string& statusJson) {
  impl_->exec("record the status of kiosk " + name,
              "UPDATE kiosks SET status = $2::jsonb, status_at = now() WHERE name = $1",
              Params().text(name).text(statusJson));
}

bool HubDatabase::setClinicUser(const std::string& name, const std::string& passwordHash) {
  const Result r = impl_->exec(
      "store clinic user " + name,
      "INSERT INTO clinic_users(name, password_hash) VALUES($1, $2) ON CONFLICT(name)"
      " DO UPDATE SET password_hash = EXCLUDED.password_hash RETURNING xmax = 0",
      Params().text(name).text(passwordHash));
  return r.text(0, 0) == "t";
}

bool HubDatabase::removeClinicUser(const std::string& name) {
  return impl_->exec("remove clinic user " + name, "DELETE FROM clinic_users WHERE name = $1 RETURNING name",
                     Params().text(name))
             .rows() == 1;
}

std::optional<std::string> HubDatabase::clinicUserHash(const std::string& name) {
  const Result r = impl_->exec("read clinic user " + name,
                               "SELECT password_hash FROM clinic_users WHERE name = $1",
                               Params().text(name));
  if (r.rows() == 0) return std::nullopt;
  return r.text(0, 0);
}

// The stored form of a login token: its SHA-256 in hex (a stolen table opens no session).
constexpr const char* kTokenSha256 = "encode(sha256(convert_to($1, 'UTF8')), 'hex')";

void HubDatabase::storeLogin(const std::string& token, const std::string& user, double lifetime_s) {
  impl_->transaction("store a login of " + user, [&] {
    impl_->exec("delete expired logins", "DELETE FROM clinic_logins WHERE expires_at < now()");
    impl_->exec("store a login of " + user,
                (std::string("INSERT INTO clinic_logins(token_sha256, user_name, expires_at)"
                             " VALUES(") + kTokenSha256 + ", $2, now() + $3 * interval '1 second')")
                    .c_str(),
                Params().text(token).text(user).real(lifetime_s));
  });
}

std::optional<std::string> HubDatabase::loginUser(const std::string& token) {
  const Result r = impl_->exec(
      "read a login",
      (std::string("SELECT user_name FROM clinic_logins WHERE token_sha256 = ") + kTokenSha256 +
       " AND expires_at > now()")
          .c_str(),
      Params().text(token));
  if (r.rows() == 0) return std::nullopt;
  return r.text(0, 0);
}

void HubDatabase::endLogin(const std::string& token) {
  impl_->exec("end a login",
              (std::string("DELETE FROM clinic_logins WHERE token_sha256 = ") + kTokenSha256).c_str(),
              Params().text(token));
}

// The dashboard's JSON is built by PostgreSQL (json_build_object, json_agg): doubles leave
// as the shortest text that reads back to the same double, NULL as null.
std::string HubDatabase::patientsJson(double silentAfter_s) {
  const Result r = impl_->exec("read the patients", R"sql(
WITH last AS (  -- per kiosk by its index (kiosk, started_at): a year of sessions is not read
  SELECT k.name AS kiosk, l.* FROM kiosks k CROSS JOIN LATERAL (
    SELECT uid, started_at, state, duration_s, mounting FROM sessions s WHERE s.kiosk = k.name
    ORDER BY started_at DESC, uid LIMIT 1) l),
measured AS (  -- the kiosk's two latest sessions with measures, n = 1 the latest
  SELECT k.name AS kiosk, m.uid, row_number() OVER (PARTITION BY k.name ORDER BY m.started_at DESC, m.uid) AS n
  FROM kiosks k CROSS JOIN LATERAL (
    SELECT uid, started_at FROM sessions s WHERE s.kiosk = k.name
      AND EXISTS (SELECT 1 FROM session_measures v WHERE v.session_uid = s.uid)
    ORDER BY started_at DESC, uid LIMIT 2) m),
trends AS (
  SELECT latest.kiosk, json_object_agg(m.measure, json_build_object(
      'latest', m.median, 'previous', p.median,
      'smallest_real_difference', m.smallest_real_difference,
      'trend', CASE WHEN m.median IS NULL OR p.median IS NULL THEN NULL
                    WHEN abs(m.median - p.median) <= coalesce(m.smallest_real_difference, 0)
                      THEN 'steady'
                    WHEN m.median > p.median THEN 'up' ELSE 'down' END) ORDER BY m.measure) AS measures
  FROM measured latest JOIN session_measures m ON m.session_uid = latest.uid
  LEFT JOIN measured before ON before.kiosk = latest.kiosk AND before.n = 2
  LEFT JOIN session_measures p ON p.session_uid = before.uid AND p.measure = m.measure
  WHERE latest.n = 1 GROUP BY latest.kiosk)
SELECT json_build_object('now', iso_utc(now()), 'silent_after_h', $1::float8 / 3600, 'patients', coalesce(json_agg(json_build_object(
  'kiosk', k.name, 'patient', k.patient,
  'sessions', (SELECT count(*) FROM sessions s WHERE s.kiosk = k.name),
  'last_session', CASE WHEN l.uid IS NULL THEN NULL ELSE json_build_object(
      'uid', l.uid, 'started_at', iso_utc(l.started_at), 'state', l.state,
      'duration_s', l.duration_s) END,
  'days_with_session_last_7', (SELECT count(DISTINCT (s.started_at AT TIME ZONE 'UTC')::date)
      FROM sessions s WHERE s.kiosk = k.name AND s.started_at > now() - interval '7 days'),
  'days_with_session_last_30', (SELECT count(DISTINCT (s.started_at AT TIME ZONE 'UTC')::date)
      FROM sessions s WHERE s.kiosk = k.name AND s.started_at > now() - interval '30 days'),
  'last_pull_at', iso_utc(k.last_success_at),
  'silent', k.last_success_at IS NULL OR k.last_success_at < now() - $1::float8 * interval '1 second',
  'pull_error', k.last_error,
  'status_at', iso_utc(k.status_at),
  'kiosk_state', k.status->>'state',
  'fault', CASE WHEN k.status->>'state' = 'fault' THEN coalesce(nullif(k.status->>'fault', ''), 'fault') END,
  'camera_moved', coalesce((k.status #>> '{mounting,camera_check,moved}')::boolean, false)
      OR coalesce((l.mounting->>'camera_moved')::boolean, false),
  'trends', coalesce(t.measures, '{}'::json)) ORDER BY k.name), '[]'::json))
FROM kiosks k LEFT JOIN last l ON l.kiosk = k.name LEFT JOIN trends t ON t.kiosk = k.name
)sql",
                               Params().real(silentAfter_s));
  return r.text(0, 0);
}

std::optional<std::string> HubDatabase::patientJson(const std::string& kiosk) {
  const Result r = impl_->exec("read patient " + kiosk, R"sql(
WITH days AS (
  SELECT DISTINCT (started_at AT TIME ZONE 'UTC')::date AS day FROM sessions WHERE kiosk = $1)
SELECT json_build_object('kiosk', k.name, 'patient', k.patient, 'until', iso_utc(now()),
  'adherence', json_build_object(
    'session_days', coalesce((SELECT json_agg(to_char(day, 'YYYY-MM-DD') ORDER BY day) FROM days), '[]'::json),
    'days_with_session_last_30', (SELECT count(*) FROM days
        WHERE day > ((now() AT TIME ZONE 'UTC') - interval '30 days')::date),
    'days_with_session_last_90', (SELECT count(*) FROM days
        WHERE day > ((now() AT TIME ZONE 'UTC') - interval '90 days')::date)),
  'sessions', coalesce((SELECT json_agg(json_build_object(
    'uid', s.uid, 'kiosk_session_id', s.kiosk_session_id, 'started_at', iso_utc(s.started_at),
    'state', s.state, 'duration_s', s.duration_s,
    'camera_moved', coalesce((s.mounting->>'camera_moved')::boolean, false),
    'metrics', (SELECT json_build_object(
        'median', json_object_agg(m.measure, m.median ORDER BY m.measure),
        'smallest_real_difference', json_object_agg(m.measure, m.smallest_real_difference ORDER BY m.measure))
      FROM session_measures m WHERE m.session_uid = s.uid HAVING count(*) > 0),
    'range_deg', (SELECT json_object_agg(j.joint, j.range_deg ORDER BY j.joint)
                FROM joint_summary j WHERE j.session_uid = s.uid))
    ORDER BY s.started_at, s.uid)
  FROM sessions s WHERE s.kiosk = k.name), '[]'::json))
FROM kiosks k WHERE k.name = $1
)sql",
                               Params().text(kiosk));
  if (r.rows() == 0) return std::nullopt;
  return r.text(0, 0);
}

std::optional<std::string> HubDatabase::sessionJson(const std::string& uid) {
  const Result r = impl_->exec("read session " + uid, R"sql(
SELECT json_build_object(
  'uid', s.uid, 'kiosk', s.kiosk, 'patient', k.patient, 'kiosk_session_id', s.kiosk_session_id,
  'state', s.state, 'started_at', iso_utc(s.started_at), 'duration_s', s.duration_s,
  'samples', s.sample_count, 'end_reason', s.end_reason, 'cut_short', s.cut_short,
  'camera', s.camera, 'error', s.error, 'mounting', s.mounting, 'subject', s.subject,
  'joints', (SELECT json_agg(json_build_object('joint', j.joint, 'min_deg', j.min_deg,
      'max_deg', j.max_deg, 'range_deg', j.range_deg, 'peak_velocity_deg_s', j.peak_velocity_deg_s)
      ORDER BY j.joint) FROM joint_summary j WHERE j.session_uid = s.uid),
  'metrics', (SELECT json_build_object('status', m.status, 'reliable_fraction', m.reliable_fraction,
      'movements', m.movements, 'measured_movements', m.measured_movements)
      FROM session_metrics m WHERE m.session_uid = s.uid),
  'measures', (SELECT json_agg(json_build_object('measure', v.measure, 'median', v.median,
      'smallest_real_difference', v.smallest_real_difference, 'movements', v.movements)
      ORDER BY v.measure) FROM session_measures v WHERE v.session_uid = s.uid),
  'movements', (SELECT json_agg(json_build_object('movement', mv.movement, 'start_s', mv.start_s,
      'end_s', mv.end_s, 'status', mv.status) ORDER BY mv.movement)
      FROM movements mv WHERE mv.session_uid = s.uid),
  'series', (SELECT CASE WHEN count(*) = 0 THEN NULL ELSE json_build_object(
      'time_s', json_agg(a.time_s ORDER BY a.sample),
      'angles_deg', json_build_object(
        'shoulder_flexion', json_agg(a.shoulder_flexion_deg ORDER BY a.sample),
        'shoulder_abduction', json_agg(a.shoulder_abduction_deg ORDER BY a.sample),
        'shoulder_rotation', json_agg(a.shoulder_rotation_deg ORDER BY a.sample),
        'elbow_flexion', json_agg(a.elbow_flexion_deg ORDER BY a.sample))) END
      FROM angles a WHERE a.session_uid = s.uid))
FROM sessions s JOIN kiosks k ON k.name = s.kiosk WHERE s.uid = $1::uuid
)sql",
                               Params().text(uid));
  if (r.rows() == 0) return std::nullopt;
  return r.text(0, 0);
}

void HubDatabase::storeSession(const std::string& kiosk, int64_t pullId,
                               const PulledSession& s) {
  const SessionInfo& info = s.info;
  const std::string what = "store session " + info.uid + " of " + kiosk;
  impl_->transaction(what, [&] {
    const Result stored = impl_->exec(
        what,
        "INSERT INTO sessions(uid, kiosk, kiosk_session_id, change_number, state, started_at,"
        " duration_s, sample_count, end_reason, cut_short, camera, error, mounting, subject,"
        " report, pulled_at)"
        " VALUES($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14, $15, now())"
        " ON CONFLICT(uid) DO UPDATE SET kiosk_session_id = EXCLUDED.kiosk_session_id,"
        " change_number = EXCLUDED.change_number, state = EXCLUDED.state,"
        " started_at = EXCLUDED.started_at, duration_s = EXCLUDED.duration_s,"
        " sample_count = EXCLUDED.sample_count, end_reason = EXCLUDED.end_reason,"
        " cut_short = EXCLUDED.cut_short, camera = EXCLUDED.camera, error = EXCLUDED.error,"
        " mounting = EXCLUDED.mounting, subject = coalesce(EXCLUDED.subject, sessions.subject),"
        " report = coalesce(EXCLUDED.report, sessions.report), pulled_at = now()"
        " WHERE sessions.kiosk = EXCLUDED.kiosk RETURNING uid",
        Params()
            .text(info.uid)
            .text(kiosk)
            .integer(info.id)
            .integer(info.changeNumber)
            .text(sessionStateName(info.state))
            .text(info.startedAt)
            .real(info.duration_s)
            .integer(info.sampleCount)
            .text(endReasonName(info.endReason))
            .boolean(info.cutShort)
            .text(info.camera)
            .text(info.error)
            .orNull(info.mounting)
            .orNull(s.subjectJson)
            .orNull(s.reportJson));
    if (stored.rows() == 0) {
      const Result owner = impl_->exec(what, "SELECT kiosk FROM sessions WHERE uid = $1",
                                       Params().text(info.uid));
      throw HubDatabaseError("hub database: session uid " + info.uid + " of kiosk " + kiosk +
                             " is already held for kiosk " +
                             (owner.rows() ? owner.text(0, 0) : std::string("?")) +
                             ": refused (a uid is unique across kiosks)");
    }
    const Params uid = Params().text(info.uid);
    if (s.samples) {
      impl_->exec(what, "DELETE FROM samples WHERE session_uid = $1", uid);
      CopyRows rows;
      for (const SampleRow& r : *s.samples) {
        rows.text(info.uid).integer(r.frameNumber).real(r.deviceTime_s).real(r.hostTime_s);
        for (const MarkerObservation& m : r.markers)
          rows.real(m.u_px).real(m.v_px).real(m.position_m.x).real(m.position_m.y)
              .real(m.position_m.z).integer(m.state);
        for (int j = 0; j < 4; ++j) rows.real(r.truthDeg ? (*r.truthDeg)[j] : kMissing);
        rows.endRow();
      }
      impl_->copy(what + ": samples", "COPY samples FROM STDIN", rows);
    }
    if (s.result) {
      for (const char* sql : {"DELETE FROM angles WHERE session_uid = $1",
                              "DELETE FROM joint_summary WHERE session_uid = $1",
                              "DELETE FROM session_metrics WHERE session_uid = $1",
                              "DELETE FROM session_measures WHERE session_uid = $1",
                              "DELETE FROM movements WHERE session_uid = $1",
                              "DELETE FROM movement_measures WHERE session_uid = $1"})
        impl_->exec(what, sql, uid);
      CopyRows angles;
      for (size_t k = 0; k < s.result->angles.size(); ++k) {
        const AngleRow& a = s.result->angles[k];
        angles.text(info.uid).integer(static_cast<int64_t>(k)).real(a.time_s);
        for (double v : a.anglesDeg) angles.real(v);
        angles.endRow();
      }
      impl_->copy(what + ": angles", "COPY angles FROM STDIN", angles);
      CopyRows joints;
      for (const JointSummary& j : s.result->joints) {
        joints.text(info.uid).text(j.joint).real(j.min_deg).real(j.max_deg).real(j.range_deg)
            .real(j.peakVelocity_degps);
        joints.endRow();
      }
      impl_->copy(what + ": joint summary", "COPY joint_summary FROM STDIN", joints);
      if (const auto& m = s.result->metrics) {
        impl_->exec(what, "INSERT INTO session_metrics VALUES($1, $2, $3, $4, $5)",
                    Params()
                        .text(info.uid)
                        .text(m->status)
                        .real(m->reliableFraction)
                        .integer(m->movements)
                        .integer(m->measuredMovements));
        CopyRows measures, movements, movementMeasures;
        for (const SessionMetricsRow::Summary& v : m->measures) {
          measures.text(info.uid).text(v.measure).real(v.median).real(v.smallestRealDifference)
              .integer(v.movements);
          measures.endRow();
        }
        for (const MovementRow& mv : m->movementRows) {
          movements.text(info.uid).integer(mv.index).real(mv.start_s).real(mv.end_s)
              .text(mv.status);
          movements.endRow();
          for (const auto& [name, value] : mv.measures) {
            movementMeasures.text(info.uid).integer(mv.index).text(name).real(value);
            movementMeasures.endRow();
          }
        }
        impl_->copy(what + ": measures", "COPY session_measures FROM STDIN", measures);
        impl_->copy(what + ": movements", "COPY movements FROM STDIN", movements);
        impl_->copy(what + ": movement measures", "COPY movement_measures FROM STDIN",
                    movementMeasures);
      }
    }
    impl_->exec(what, "UPDATE kiosks SET cursor = greatest(cursor, $2) WHERE name = $1",
                Params().text(kiosk).integer(info.changeNumber));
    impl_->exec(what,
                "UPDATE pulls SET sessions_stored = sessions_stored + 1,"
                " cursor_after = greatest(cursor_after, $2) WHERE id = $1",
                Params().integer(pullId).integer(info.changeNumber));
  });
}

}  // namespace armcap::daemon
