// The pull of one kiosk: its REST API's change feed (daemon/daemon.md) into PulledSession rows.
#include <armcap/daemon/hub/hub_puller.h>

#include <armcap/algo/types.h>
#include <armcap/daemon/log.h>

#include "kiosk_client.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>

namespace armcap::daemon {

namespace {

using json = nlohmann::json;

// A kiosk answer the hub cannot use: the pull fails with this line.
class BadAnswer : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

double nowUnix_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// JSON null (the kiosk's NaN) -> NaN.
double real(const json& v) { return v.is_number() ? v.get<double>() : kMissing; }

json getJson(KioskClient& client, const std::string& path, bool allowNotFound, bool& notFound) {
  const KioskResponse res = client.get(path);
  if (res.status == 0) throw BadAnswer("GET " + path + ": " + res.error);
  notFound = res.status == 404;
  if (notFound && allowNotFound) return nullptr;
  if (res.status != 200) {
    const json error = json::parse(res.body, nullptr, false);
    const std::string detail =
        error.is_object() ? error.value("error", "") + ": " + error.value("detail", "") : res.body.substr(0, 200);
    throw BadAnswer("GET " + path + ": HTTP " + std::to_string(res.status) + " " + detail);
  }
  json body = json::parse(res.body, nullptr, false);
  if (body.is_discarded() || !body.is_object()) throw BadAnswer("GET " + path + ": not a JSON object");
  return body;
}

json getJson(KioskClient& client, const std::string& path) {
  bool notFound = false;
  return getJson(client, path, false, notFound);
}

SessionInfo sessionFrom(const json& m) {
  SessionInfo s;
  s.id = m.at("id").get<int64_t>();
  s.uid = m.at("uid").get<std::string>();
  s.changeNumber = m.at("change").get<int64_t>();
  s.state = parseSessionState(m.at("state").get<std::string>());
  s.startedAt = m.at("started_at").get<std::string>();
  s.duration_s = real(m.at("duration_s"));
  s.sampleCount = m.at("samples").get<int64_t>();
  s.endReason = parseEndReason(m.value("end_reason", ""));
  s.cutShort = m.value("cut_short", false);
  s.camera = m.value("camera", "");
  s.error = m.value("error", "");
  if (m.contains("mounting") && m["mounting"].is_object()) s.mounting = m["mounting"].dump();
  return s;
}

// The samples endpoint's columns, in the order the rows carry them.
std::vector<std::string> sampleColumns() {
  std::vector<std::string> columns = {"frame", "device_time_s", "host_time_s"};
  for (const char* marker : {"shoulder", "elbow", "hand"})
    for (const char* field : {"u_px", "v_px", "x_m", "y_m", "z_m", "state"})
      columns.push_back(std::string(marker) + "_" + field);
  for (const char* joint : algo::kJointNames) columns.push_back(std::string("truth_") + joint + "_deg");
  return columns;
}

std::vector<SampleRow> samplesFrom(const json& body) {
  if (body.at("columns").get<std::vector<std::string>>() != sampleColumns())
    throw BadAnswer("samples: unexpected columns (another armcapd version?)");
  std::vector<SampleRow> rows;
  for (const json& row : body.at("rows")) {
    if (!row.is_array() || row.size() != 25) throw BadAnswer("samples: a row without 25 values");
    SampleRow r;
    r.frameNumber = row[0].get<int64_t>();
    r.deviceTime_s = row[1].get<double>();
    r.hostTime_s = row[2].get<double>();
    for (int m = 0; m < kMarkerCount; ++m) {
      const size_t at = 3 + 6 * static_cast<size_t>(m);
      MarkerObservation& o = r.markers[m];
      o.u_px = real(row[at]);
      o.v_px = real(row[at + 1]);
      o.position_m = {real(row[at + 2]), real(row[at + 3]), real(row[at + 4])};
      o.state = row[at + 5].get<int>();
    }
    if (!row[21].is_null()) r.truthDeg = std::array<double, 4>{real(row[21]), real(row[22]), real(row[23]), real(row[24])};
    rows.push_back(r);
  }
  return rows;
}

PulledSession::Result resultFrom(const json& detail, const json& metrics) {
  PulledSession::Result result;
  const json& series = detail.at("series");
  const json& times = series.at("time_s");
  const json& angles = series.at("angles_deg");
  for (size_t k = 0; k < times.size(); ++k) {
    AngleRow row;
    row.time_s = times[k].get<double>();
    for (int j = 0; j < 4; ++j) row.anglesDeg[j] = real(angles.at(algo::kJointNames[j]).at(k));
    result.angles.push_back(row);
  }
  for (const json& j : detail.at("joints")) {
    if (j.at("range_deg").is_null()) continue;  // no summary stored for it
    result.joints.push_back({j.at("joint").get<std::string>(), real(j["min_deg"]),
                             real(j["max_deg"]), real(j["range_deg"]),
                             real(j.value("peak_velocity_deg_s", json(nullptr)))});
  }
  if (!metrics.is_null()) {
    SessionMetricsRow m;
    const json& summary = metrics.at("summary");
    m.status = summary.at("status").get<std::string>();
    m.reliableFraction = summary.at("reliable_fraction").get<double>();
    m.movements = summary.at("movements").get<int>();
    m.measuredMovements = summary.at("measured_movements").get<int>();
    for (const auto& [name, median] : summary.at("median").items())
      m.measures.push_back({name, real(median), real(summary.at("smallest_real_difference").at(name)),
                            summary.at("defined_movements").at(name).get<int>()});
    for (const json& mv : metrics.at("movements")) {
      MovementRow row;
      row.index = mv.at("index").get<int>();
      row.start_s = mv.at("start_s").get<double>();
      row.end_s = mv.at("end_s").get<double>();
      row.status = mv.at("status").get<std::string>();
      if (mv.at("measures").is_object())
        for (const auto& [name, value] : mv["measures"].items()) row.measures.emplace_back(name, real(value));
      m.movementRows.push_back(row);
    }
    result.metrics = m;
  }
  return result;
}

// Fetches what the hub lacks of one listed session; false when the kiosk no longer has it.
bool fetchSession(KioskClient& client, HubDatabase& database, const json& entry,
                  int samplesPageSize, PulledSession& out) {
  out.info = sessionFrom(entry);
  const std::string base = "/api/v1/sessions/" + std::to_string(out.info.id);
  bool gone = false;
  // samples_removed: the kiosk removed them after a hub (this one, or one whose database this
  // is not) confirmed it holds them; there is nothing to fetch, and what is stored stays.
  if (out.info.state != SessionState::Recording && !entry.value("samples_removed", false) &&
      database.storedSampleCount(out.info.uid) != std::optional<int64_t>(out.info.sampleCount)) {
    // In pages of samplesPageSize, each from the frame after the previous page's last.
    out.samples.emplace();
    std::string after;
    for (;;) {
      const json page = getJson(client,
                                base + "/samples?limit=" + std::to_string(samplesPageSize) +
                                    (after.empty() ? "" : "&after_frame=" + after),
                                true, gone);
      if (gone) return false;
      const std::vector<SampleRow> rows = samplesFrom(page);
      out.samples->insert(out.samples->end(), rows.begin(), rows.end());
      const json next = page.value("next_after_frame", json(nullptr));
      if (next.is_null()) break;
      if (rows.empty() || !next.is_number_integer() || next.get<int64_t>() != rows.back().frameNumber)
        throw BadAnswer("samples: next_after_frame is not the page's last frame");
      after = std::to_string(next.get<int64_t>());
    }
  }
  if (out.info.state == SessionState::Done) {
    const json detail = getJson(client, base, true, gone);
    if (gone) return false;
    if (detail.contains("report") && detail["report"].is_object()) out.reportJson = detail["report"].dump();
    const json& session = detail.at("session");
    if (session.contains("subject") && session["subject"].is_object())
      out.subjectJson = session["subject"].dump();
    bool noMetrics = false;
    const json metrics = getJson(client, base + "/metrics", true, noMetrics);
    out.result = resultFrom(detail, metrics);
  }
  return true;
}

// Tells the kiosk the hub holds a session it has just committed, with all its samples, so
// that the kiosk's retention may remove them there (daemon/daemon.md "Retention"). Sessions
// still recording, or whose samples the hub does not hold, are not acknowledged. A refusal
// or an error costs nothing but the acknowledgement: the next pull of the session sends it
// again; false when it was not recorded.
bool acknowledgeHeld(KioskClient& client, HubDatabase& database, const HubKiosk& kiosk,
                     const SessionInfo& session, bool& warned) {
  if (session.state == SessionState::Recording ||
      database.storedSampleCount(session.uid) != std::optional<int64_t>(session.sampleCount))
    return false;
  const json body = {{"sessions", json::array({{{"uid", session.uid}, {"samples", session.sampleCount}}})}};
  const KioskResponse res = client.post("/api/v1/sessions/acknowledge", body.dump());
  const json answer = res.status == 200 ? json::parse(res.body, nullptr, false) : json();
  if (answer.is_object() && answer.contains("acknowledged") && answer["acknowledged"].is_array() &&
      answer["acknowledged"].size() == 1)
    return true;
  if (!warned) {  // once per pull: a kiosk without retention answers 404 to each
    warned = true;
    logWarning("hub: %s: the kiosk did not record that the hub holds session %s (%s); its "
               "retention keeps the samples",
               kiosk.name.c_str(), session.uid.c_str(),
               res.status == 0 ? res.error.c_str() : ("HTTP " + std::to_string(res.status) + " " + res.body.substr(0, 200)).c_str());
  }
  return false;
}

}  // namespace

PullOutcome pullKiosk(HubDatabase& database, const HubConfig& config, const HubKiosk& kiosk,
                      const std::string& trigger, const std::function<bool()>& stopRequested) {
  PullOutcome outcome;
  if (!database.tryLockKiosk(kiosk.name)) {
    outcome.skipped = true;
    outcome.error = "another armcap-hub process is pulling " + kiosk.name;
    return outcome;
  }
  struct Unlock {
    HubDatabase& db;
    const std::string& name;
    ~Unlock() {
      try {
        db.unlockKiosk(name);
      } catch (const HubDatabaseError&) {
        // a lost connection has released the lock with itself
      }
    }
  } unlock{database, kiosk.name};

  const HubKioskState state = database.kioskState(kiosk.name);
  outcome.cursorBefore = outcome.cursorAfter = state.cursor;
  const int64_t pullId = database.beginPull(kiosk.name, trigger, state.cursor);
  try {
    KioskClient client(kiosk, config.requestTimeout_s);
    std::string databaseId = state.databaseId;
    bool acknowledgementWarned = false;
    for (bool more = true; more && !outcome.stopped;) {
      const json page = getJson(client, "/api/v1/sessions?changed_after=" +
                                            std::to_string(outcome.cursorAfter) +
                                            "&limit=" + std::to_string(config.pageSize));
      // Change numbers count within one kiosk database: another one (the kiosk reinstalled)
      // numbers from 1 again, and the cursor starts over under its identity.
      const std::string answeredFrom = page.value("database_id", "");
      if (!answeredFrom.empty() && answeredFrom != databaseId) {
        if (databaseId.empty()) {
          database.setKioskDatabaseId(kiosk.name, answeredFrom);
        } else {
          logWarning("hub: %s: the kiosk answers from another database (%s, was %s): a new "
                     "installation; pulling it from the start",
                     kiosk.name.c_str(), answeredFrom.c_str(), databaseId.c_str());
          database.restartKioskCursor(kiosk.name, pullId, answeredFrom);
          outcome.cursorAfter = 0;
          databaseId = answeredFrom;
          continue;
        }
        databaseId = answeredFrom;
      }
      const json& sessions = page.at("sessions");
      more = static_cast<int>(sessions.size()) == config.pageSize;
      for (const json& entry : sessions) {
        if (stopRequested && stopRequested()) {
          outcome.stopped = true;
          break;
        }
        PulledSession session;
        if (!fetchSession(client, database, entry, config.samplesPageSize, session)) {
          logInfo("hub: %s: session %lld went away during the pull (deleted on the kiosk)",
                  kiosk.name.c_str(), static_cast<long long>(session.info.id));
          continue;
        }
        database.storeSession(kiosk.name, pullId, session);
        ++outcome.sessionsStored;
        outcome.cursorAfter = std::max(outcome.cursorAfter, session.info.changeNumber);
        const bool acknowledged =
            acknowledgeHeld(client, database, kiosk, session.info, acknowledgementWarned);
        logInfo("hub: %s: stored session %s (kiosk id %lld, %s, change %lld%s)", kiosk.name.c_str(),
                session.info.uid.c_str(), static_cast<long long>(session.info.id),
                sessionStateName(session.info.state),
                static_cast<long long>(session.info.changeNumber),
                acknowledged ? ", acknowledged" : "");
      }
      if (sessions.empty()) more = false;
    }
    // The kiosk's state as the pull ends (fault, camera check), for the clinic dashboard.
    if (!outcome.stopped) database.setKioskStatus(kiosk.name, getJson(client, "/api/v1/status").dump());
    outcome.ok = !outcome.stopped;
  } catch (const HubDatabaseError& e) {
    if (e.connectionLost()) throw;
    outcome.error = e.what();
  } catch (const BadAnswer& e) {
    outcome.error = e.what();
  } catch (const ConfigError& e) {
    outcome.error = e.what();
  } catch (const json::exception& e) {
    outcome.error = std::string("unexpected answer: ") + e.what();
  }
  if (outcome.stopped) {
    database.finishPull(pullId, "stopped", "armcap-hub stopped before the end", 0);
  } else if (outcome.ok) {
    database.finishPull(pullId, "ok", "", 0);
  } else {
    const double delay_s = backoffDelay_s(config, state.failures + 1);
    database.finishPull(pullId, "error", outcome.error, nowUnix_s() + delay_s);
    logWarning("hub: %s: pull failed after %d sessions: %s (next attempt in %.0f s)",
               kiosk.name.c_str(), outcome.sessionsStored, outcome.error.c_str(), delay_s);
  }
  return outcome;
}

}  // namespace armcap::daemon
