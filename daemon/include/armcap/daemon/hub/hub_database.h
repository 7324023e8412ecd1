// armcap-hub's PostgreSQL database (daemon/hub/hub.md "Schema"): the kiosks with their pull
// cursors, every session pulled with its samples, angles and measures, and a record of each
// pull. libpq stays inside hub_database.cpp.
#pragma once

#include <armcap/daemon/hub/hub_config.h>
#include <armcap/daemon/storage.h>  // the kiosk's row types: the hub stores the same rows

#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace armcap::daemon {

/// A database that cannot be reached, migrated or written: what() names the operation and
/// PostgreSQL's message. connectionLost(): the server went away (reconnect and retry later).
class HubDatabaseError : public std::runtime_error {
 public:
  explicit HubDatabaseError(const std::string& what, bool connectionLost = false)
      : std::runtime_error(what), connectionLost_(connectionLost) {}
  bool connectionLost() const { return connectionLost_; }

 private:
  bool connectionLost_;
};

/// What the hub knows of a kiosk between pulls.
struct HubKioskState {
  int64_t cursor = 0;            ///< the largest change number stored (the kiosk's changed_after)
  int failures = 0;              ///< failed pulls in a row
  double nextAttemptUnix_s = 0;  ///< no scheduled pull before this (backoff); 0 = any time
  double lastSuccessUnix_s = 0;  ///< end of the last pull that succeeded; 0 = never
  std::string lastError;         ///< of the last failed pull; "" after a success
  std::string databaseId;        ///< the kiosk database the cursor counts in; "" = not known
};

/// One session as pulled from its kiosk, stored under its uid.
struct PulledSession {
  SessionInfo info;         ///< uid, the kiosk's id, state, times, change number, sample count
  std::string subjectJson;  ///< the session's subject as JSON; "" = not known
  std::string reportJson;   ///< report.json; "" = none yet
  /// The captured samples; absent = keep what the hub holds (they do not change once the
  /// recording has ended).
  std::optional<std::vector<SampleRow>> samples;
  /// The processing result; absent = keep what the hub holds. Present replaces all of it.
  struct Result {
    std::vector<AngleRow> angles;
    std::vector<JointSummary> joints;
    std::optional<SessionMetricsRow> metrics;  ///< with movementRows
  };
  std::optional<Result> result;
};

/// What the FHIR export needs of one stored session (fhir_export.h).
struct HubSessionExport {
  std::string uid;
  std::string kiosk;
  std::string patient;    ///< the kiosk's patient label
  std::string state;      ///< the kiosk's state name ("done" once processed)
  std::string startedAt;  ///< ISO 8601 UTC with milliseconds, "2026-12-12T07:01:02.000Z"
  std::string endedAt;    ///< startedAt + duration_s, the same form
  std::string side;       ///< "right" | "left" (the session's subject); "" = not known
  std::vector<JointSummary> joints;
  std::optional<SessionMetricsRow> metrics;  ///< summary and medians; no movementRows
};

/// One row of the pull record.
struct PullRecord {
  int64_t id = 0;
  std::string kiosk;
  std::string trigger;  ///< "schedule" | "demand"
  std::string outcome;  ///< "running" | "ok" | "error" | "interrupted"
  int64_t cursorBefore = 0;
  int64_t cursorAfter = 0;
  int sessionsStored = 0;
  std::string error;
};

/// A kiosk's figures for the hub's /metrics.
struct HubKioskMetrics {
  std::string name;
  int failures = 0;            ///< failed pulls in a row
  bool everPulled = false;     ///< a pull has succeeded once
  double lastGoodPullAge_s = 0;
  int64_t sessionsHeld = 0;
  int64_t sessionsPulled = 0;  ///< sessions stored over all pulls (changed ones again)
  int64_t pullErrors = 0;      ///< pulls that failed
};

/// One connection to the hub's database. Opening connects and migrates the schema (under a
/// lock, so two hubs starting at once do not both migrate). One thread at a time.
class HubDatabase {
 public:
  explicit HubDatabase(const std::string& connection);
  ~HubDatabase();
  HubDatabase(const HubDatabase&) = delete;
  HubDatabase& operator=(const HubDatabase&) = delete;

  /// The schema version this build writes; the database's after opening.
  static int currentSchemaVersion();
  int schemaVersion();

  /// Adds the kiosk or updates its patient label and URL (the cursor stays).
  void registerKiosk(const HubKiosk& kiosk);
  HubKioskState kioskState(const std::string& name);

  /// The kiosk's database identity as its change feed gives it, the first time it is seen.
  void setKioskDatabaseId(const std::string& name, const std::string& databaseId);
  /// The kiosk answers from another database than the cursor's (reinstalled): the cursor
  /// goes back to 0 under the new identity, and so does the pull record's cursor_after.
  void restartKioskCursor(const std::string& name, int64_t pullId, const std::string& databaseId);

  /// A lock on pulling the kiosk for this connection (PostgreSQL advisory lock): false while
  /// another hub process pulls it. Released by unlockKiosk() or when the connection ends
  /// (also when the process is killed).
  bool tryLockKiosk(const std::string& name);
  void unlockKiosk(const std::string& name);

  /// A new pull record ("running"); its id.
  int64_t beginPull(const std::string& kiosk, const std::string& trigger, int64_t cursorBefore);
  /// Closes the record with outcome "ok" (the kiosk's failures reset), "error" (one more
  /// failure, no scheduled attempt before nextAttemptUnix_s) or "stopped" (the hub stopped
  /// between two sessions: the kiosk's record is not touched).
  void finishPull(int64_t pullId, const std::string& outcome, const std::string& error,
                  double nextAttemptUnix_s);
  /// Pull records left "running" by a hub process that no longer exists become
  /// "interrupted"; how many.
  int closeInterruptedPulls();
  std::vector<PullRecord> pulls(const std::string& kiosk, int limit);

  /// Every kiosk's figures, by name.
  std::vector<HubKioskMetrics> kioskMetrics();

  /// How many samples the hub holds for a session; nullopt when it does not hold the session.
  std::optional<int64_t> storedSampleCount(const std::string& uid);

  /// A stored session's joint summary and measures for export; nullopt when the hub does
  /// not hold the uid.
  std::optional<HubSessionExport> sessionExport(const std::string& uid);

  /// The kiosk's answer to GET /api/v1/status (JSON text) as of now: its state, fault and
  /// camera check, for the clinic dashboard.
  void setKioskStatus(const std::string& name, const std::string& statusJson);

  /// The clinic dashboard's users: adds the user or replaces its password hash (crypt(3)
  /// form, hub_passwords.h); true when the user is new.
  bool setClinicUser(const std::string& name, const std::string& passwordHash);
  /// Removes the user and its logins; false when there was none.
  bool removeClinicUser(const std::string& name);
  /// The user's password hash; nullopt when there is no such user.
  std::optional<std::string> clinicUserHash(const std::string& name);
  /// A login of the user lasting lifetime_s, under the token (only its SHA-256 is stored);
  /// expired logins are deleted on the way.
  void storeLogin(const std::string& token, const std::string& user, double lifetime_s);
  /// The user of the token's login while it lasts; nullopt otherwise.
  std::optional<std::string> loginUser(const std::string& token);
  void endLogin(const std::string& token);

  /// The clinic dashboard's answers as JSON text (daemon/hub/hub.md "Clinic dashboard"):
  /// every kiosk's patient at a glance (a kiosk with no successful pull for silentAfter_s is
  /// silent); one patient's sessions with their measures, nullopt for an unknown kiosk; one
  /// session with its angles and measures, nullopt for a uid the hub does not hold.
  std::string patientsJson(double silentAfter_s);
  std::optional<std::string> patientJson(const std::string& kiosk);
  std::optional<std::string> sessionJson(const std::string& uid);

  /// Stores one session in one transaction, keyed by its uid (inserted or replaced, so a
  /// repeat stores the same rows again), and in the same transaction moves the kiosk's cursor
  /// up to the session's change number and counts it in the pull record: after a crash
  /// either all of it is there or none. A uid held by another kiosk is refused (throws).
  void storeSession(const std::string& kiosk, int64_t pullId, const PulledSession& session);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace armcap::daemon
