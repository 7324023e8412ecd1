// JSON views of armcapd's status and database for the REST API, and its /metrics text.
#include "api_views.h"

#include <armcap/algo/metrics.h>
#include <armcap/daemon/formats.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>

namespace armcap::daemon::api {

namespace {

using json = nlohmann::json;

// The joints in the order of AngleRow::anglesDeg.
using algo::kJointNames;

// JSON has no NaN: a missing value is null.
json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::optional<json> parsedReport(Storage& storage, int64_t sessionId) {
  const auto text = storage.resultFile(sessionId, "report.json");
  if (!text) return std::nullopt;
  json report = json::parse(*text, nullptr, /*allow_exceptions=*/false);
  if (report.is_discarded()) return std::nullopt;
  return report;
}

// The few figures a clinician scans in the list: is this session worth trusting?
json qualitySummary(const json& report) {
  json q = json::object();
  const json input = report.value("input", json::object());
  q["measured_rate_Hz"] = input.value("measured_rate_Hz", json(nullptr));
  q["present_fraction"] = input.value("present_fraction", json::object());
  const json ik = report.value("ik", json::object());
  q["ik_status"] = ik.value("status", json(nullptr));
  if (ik.contains("residuals_mm")) q["residuals_mm"] = ik["residuals_mm"];
  if (ik.contains("samples") && ik.contains("estimated_samples") && ik["samples"].is_number() &&
      ik["samples"].get<double>() > 0)
    q["estimated_fraction"] = ik["estimated_samples"].get<double>() / ik["samples"].get<double>();
  if (report.contains("tracking")) q["tracking"] = report["tracking"].value("markers", json());
  // Per joint, the fraction of its samples measured from the markers (angles_trust.csv).
  const json trust = report.value("angle_trust", json::object());
  json measured = json::object();
  for (const char* joint : kJointNames) {
    const json counts = trust.value(joint, json::object()).value("samples", json::object());
    double all = 0.0;
    for (const auto& [kind, n] : counts.items())
      if (n.is_number()) all += n.get<double>();
    if (all > 0) measured[joint] = counts.value("measured", 0.0) / all;
  }
  q["measured_fraction"] = measured;
  return q;
}

// Per joint, the spans of samples that are not measured from the markers (report.json's
// angle_trust): [{start_s, end_s, trust}], trust bridged / constrained / not_observable /
// not_estimated; every joint present, an empty list when all its samples were measured.
json trustSpans(const json& report) {
  const json trust = report.value("angle_trust", json::object());
  json out = json::object();
  for (const char* joint : kJointNames) {
    json spans = json::array();
    for (const json& i : trust.value(joint, json::object()).value("intervals", json::array()))
      if (i.is_object() && i.contains("start_s") && i.contains("end_s") && i.contains("trust"))
        spans.push_back({{"start_s", i["start_s"]}, {"end_s", i["end_s"]}, {"trust", i["trust"]}});
    out[joint] = spans;
  }
  return out;
}

json sessionMeta(const SessionInfo& s) {
  json m = {{"id", s.id},
            {"uid", s.uid},
            {"state", sessionStateName(s.state)},
            {"started_at", s.startedAt},
            {"duration_s", number(s.duration_s)},
            {"samples", s.sampleCount},
            {"end_reason", endReasonName(s.endReason)},
            {"cut_short", s.cutShort},
            {"camera", s.camera},
            {"change", s.changeNumber},
            {"samples_removed", s.samplesRemoved}};
  if (!s.error.empty()) m["error"] = s.error;
  // Where its body_from_camera came from (null: recorded before the box kept it).
  const json mounting = json::parse(s.mounting, nullptr, false);
  m["mounting"] = mounting.is_object() ? mounting : json(nullptr);
  return m;
}

json mountingStatusJson(const MountingStatus& m) {
  json out = {{"calibrated", m.calibrated},
              {"kind", m.kind},
              {"source", m.source},
              {"status", m.status},
              {"measured_at", m.measuredAt.empty() ? json(nullptr) : json(m.measuredAt)},
              {"tilt_deg", number(m.tilt_deg)},
              {"roll_deg", number(m.roll_deg)},
              {"yaw_deg", number(m.yaw_deg)},
              {"spread_deg", number(m.spread_deg)},
              {"frames_used", m.framesUsed},
              {"verdict", m.calibrated ? json(m.verdict) : json(nullptr)},
              {"reason", m.calibrated ? json(m.reason) : json(nullptr)},
              {"last_attempt", nullptr}};
  if (!m.lastAttemptAt.empty())
    out["last_attempt"] = {{"measured_at", m.lastAttemptAt},
                           {"verdict", m.lastAttemptVerdict},
                           {"reason", m.lastAttemptReason}};
  const CameraCheckStatus& c = m.cameraCheck;
  out["camera_check"] = {{"status", c.status},
                         {"moved", c.moved},
                         {"moved_angle_deg", number(c.movedAngle_deg)},
                         {"moved_at", c.moved ? json(c.movedAt) : json(nullptr)},
                         {"last_angle_deg", number(c.lastAngle_deg)},
                         {"last_gravity_change_deg", number(c.lastGravityChange_deg)},
                         {"last_checked_at", c.lastCheckedAt.empty() ? json(nullptr) : json(c.lastCheckedAt)},
                         {"last_reason", c.lastReason}};
  return out;
}

// The job's per joint range and peak velocity (algo/metrics jointRanges), as stored.
json jointSummaries(Storage& storage, int64_t sessionId) {
  json joints = json::array();
  const std::vector<JointSummary> ranges = storage.jointSummary(sessionId);
  for (int j = 0; j < 4; ++j) {
    json entry = {{"joint", kJointNames[j]},
                  {"min_deg", nullptr},
                  {"max_deg", nullptr},
                  {"range_deg", nullptr},
                  {"peak_velocity_deg_s", nullptr}};
    for (const JointSummary& r : ranges)
      if (r.joint == kJointNames[j]) {
        entry["min_deg"] = number(r.min_deg);
        entry["max_deg"] = number(r.max_deg);
        entry["range_deg"] = number(r.range_deg);
        entry["peak_velocity_deg_s"] = number(r.peakVelocity_degps);
      }
    joints.push_back(entry);
  }
  return joints;
}

// The hand marker's conditioned path (body frame, metres) from the stored markers.trc, the
// same numbers the clinician downloads; null when the session has no result yet.
json handPath(Storage& storage, int64_t sessionId) {
  const auto trc = storage.resultFile(sessionId, "markers.trc");
  if (!trc) return nullptr;
  try {
    std::istringstream in(*trc);
    const MarkerTable table = readTrc(in, "markers.trc");
    const size_t hand = table.indexOf("hand");
    if (hand >= table.names.size()) return nullptr;
    json x = json::array(), y = json::array(), z = json::array();
    for (const algo::Vec3& p : table.positions_m[hand]) {
      x.push_back(number(p.x));
      y.push_back(number(p.y));
      z.push_back(number(p.z));
    }
    return {{"time_s", table.time_s}, {"x", x}, {"y", y}, {"z", z}};
  } catch (const std::exception&) {
    return nullptr;  // a stored file we cannot read must not take the whole answer down
  }
}

// Every answer is dumped with invalid UTF-8 replaced by U+FFFD: a camera name, a stored
// error or a request echo that is not UTF-8 must not throw (and end armcapd) mid-request.
std::string dumpJson(const json& value) {
  return value.dump(-1, ' ', false, json::error_handler_t::replace);
}

void appendMetric(std::string& out, const char* name, const char* type, const char* help) {
  out += "# HELP ";
  out += name;
  out += ' ';
  out += help;
  out += "\n# TYPE ";
  out += name;
  out += ' ';
  out += type;
  out += '\n';
}

void appendSample(std::string& out, const std::string& name, double value) {
  char buf[64];
  std::snprintf(buf, sizeof buf, " %.9g\n", value);
  out += name;
  out += buf;
}

}  // namespace

std::string errorJson(const std::string& error, const std::string& detail) {
  // detail echoes the request (path, query values): invalid UTF-8 there made dump() throw
  // in the HTTP worker's error handler and terminate armcapd (found by fuzz_api).
  return dumpJson(json{{"error", error}, {"detail", detail}});
}

std::string statusJson(const StatusSnapshot& s) {
  json out = {
      {"state", s.state},
      {"fault", s.fault},
      {"leds",
       {{"ready", s.leds[0]},
        {"recording", s.leds[1]},
        {"processing", s.leds[2]},
        {"fault", s.leds[3]}}},
      {"queue", s.queue},
      {"version", s.version},
      {"uptime_s", s.uptime_s},
      {"camera", {{"ok", s.cameraOk}, {"description", s.camera}}},
      {"storage", {{"ok", s.storageOk}, {"error", s.storageError}}},
      {"frames_captured", s.framesCaptured},
      {"samples_dropped", s.samplesDropped},
      {"frames_wrong_size", s.framesWrongSize},
      {"frames_garbage_depth", s.framesGarbageDepth},
      {"session", nullptr},
      {"mounting", mountingStatusJson(s.mounting)},
  };
  if (s.sessionId != 0) out["session"] = {{"id", s.sessionId}, {"elapsed_s", s.sessionElapsed_s}};
  return dumpJson(out);
}

namespace {

json sessionList(Storage& storage, const std::vector<SessionInfo>& sessions) {
  json list = json::array();
  for (const SessionInfo& s : sessions) {
    json entry = sessionMeta(s);
    const auto report = s.state == SessionState::Done ? parsedReport(storage, s.id) : std::nullopt;
    entry["quality"] = report ? qualitySummary(*report) : json(nullptr);
    list.push_back(entry);
  }
  return list;
}

}  // namespace

std::string sessionsJson(Storage& storage, double sinceUnix_s, int limit) {
  return dumpJson(json{{"sessions", sessionList(storage, storage.sessions(sinceUnix_s, limit))}});
}

std::string changedSessionsJson(Storage& storage, int64_t changedAfter, int limit) {
  return dumpJson(
      json{{"database_id", storage.databaseId()},
           {"sessions", sessionList(storage, storage.sessionsChangedAfter(changedAfter, limit))}});
}

std::optional<std::string> sessionSamplesJson(Storage& storage, int64_t sessionId,
                                              int64_t afterFrame, int limit) {
  const auto session = storage.session(sessionId);
  if (!session) return std::nullopt;
  json columns = {"frame", "device_time_s", "host_time_s"};
  for (const char* marker : {"shoulder", "elbow", "hand"})
    for (const char* field : {"u_px", "v_px", "x_m", "y_m", "z_m", "state"})
      columns.push_back(std::string(marker) + "_" + field);
  for (int j = 0; j < 4; ++j) columns.push_back(std::string("truth_") + kJointNames[j] + "_deg");
  json rows = json::array();
  const std::vector<SampleRow> page = storage.samplesAfter(sessionId, afterFrame, limit);
  for (const SampleRow& r : page) {
    json row = {r.frameNumber, r.deviceTime_s, r.hostTime_s};
    for (const MarkerObservation& m : r.markers) {
      for (double v : {m.u_px, m.v_px, m.position_m.x, m.position_m.y, m.position_m.z})
        row.push_back(number(v));
      row.push_back(m.state);
    }
    for (int j = 0; j < 4; ++j) row.push_back(r.truthDeg ? number((*r.truthDeg)[j]) : json(nullptr));
    rows.push_back(std::move(row));
  }
  const json next = static_cast<int>(page.size()) == limit ? json(page.back().frameNumber) : json(nullptr);
  return dumpJson(json{{"session", sessionMeta(*session)},
                       {"columns", columns},
                       {"rows", rows},
                       {"next_after_frame", next}});
}

std::optional<std::string> sessionDetailJson(Storage& storage, int64_t sessionId) {
  const auto session = storage.session(sessionId);
  if (!session) return std::nullopt;
  json out = {{"session", sessionMeta(*session)}};
  if (const auto subject = storage.subject(session->subjectId))
    out["session"]["subject"] = {{"side", subject->side},
                                 {"upper_arm_length_m", subject->upperArmLength_m},
                                 {"forearm_length_m", subject->forearmLength_m},
                                 {"height_m", subject->height_m},
                                 {"mass_kg", subject->mass_kg},
                                 {"sex", subject->sex}};
  const auto report = parsedReport(storage, sessionId);
  out["report"] = report ? *report : json(nullptr);
  out["quality"] = report ? qualitySummary(*report) : json(nullptr);

  const std::vector<AngleRow> rows = storage.angles(sessionId);
  out["joints"] = jointSummaries(storage, sessionId);
  json times = json::array();
  json angles = json::object();
  for (int j = 0; j < 4; ++j) angles[kJointNames[j]] = json::array();
  for (const AngleRow& row : rows) {
    times.push_back(row.time_s);
    for (int j = 0; j < 4; ++j) angles[kJointNames[j]].push_back(number(row.anglesDeg[j]));
  }
  out["series"] = {{"time_s", times},
                   {"angles_deg", angles},
                   {"trust", report ? trustSpans(*report) : json(nullptr)},
                   {"hand_m", handPath(storage, sessionId)}};

  json files = json::array();
  for (const char* name : {"angles.csv", "angles.mot", "markers.trc", "report.json", "metrics.json"})
    if (storage.resultFile(sessionId, name)) files.push_back(name);
  out["files"] = files;
  return dumpJson(out);
}

namespace {

// Each measure's unit and meaning (algo/metrics.h), for whoever reads the numbers.
// Whether a stored median is within the system's noise (algo::withinNoise), by its name.
bool medianWithinNoise(const std::string& name, double median) {
  const std::optional<algo::Measure> measure = algo::measureNamed(name);
  return measure && algo::withinNoise(*measure, median);
}

json summaryJson(const SessionMetricsRow& m) {
  json median = json::object(), srd = json::object(), defined = json::object(),
       withinNoise = json::object();
  for (const SessionMetricsRow::Summary& v : m.measures) {
    median[v.measure] = number(v.median);
    srd[v.measure] = number(v.smallestRealDifference);
    withinNoise[v.measure] = medianWithinNoise(v.measure, v.median);
    defined[v.measure] = v.movements;
  }
  return {{"status", m.status},
          {"reliable_fraction", m.reliableFraction},
          {"movements", m.movements},
          {"measured_movements", m.measuredMovements},
          {"median", median},
          {"smallest_real_difference", srd},
          {"within_noise", withinNoise},
          {"defined_movements", defined}};
}

// The UTC calendar day of a stored start time ("2026-12-12T07:01:02Z" -> "2026-12-12").
std::string dayOf(const std::string& isoUtc) { return isoUtc.substr(0, 10); }

}  // namespace

std::optional<std::string> sessionMetricsJson(Storage& storage, int64_t sessionId,
                                              std::string& missingReason) {
  const auto session = storage.session(sessionId);
  if (!session) {
    missingReason = "no session " + std::to_string(sessionId);
    return std::nullopt;
  }
  const auto metrics = storage.sessionMetrics(sessionId);
  if (!metrics) {
    missingReason = "session " + std::to_string(sessionId) + " is " +
                    sessionStateName(session->state) + " and has no metrics";
    return std::nullopt;
  }
  json movements = json::array();
  for (const MovementRow& mv : metrics->movementRows) {
    json measures = nullptr;
    if (!mv.measures.empty()) {
      measures = json::object();
      for (const auto& [name, value] : mv.measures) measures[name] = number(value);
    }
    movements.push_back({{"index", mv.index},
                         {"start_s", mv.start_s},
                         {"end_s", mv.end_s},
                         {"status", mv.status},
                         {"measures", measures}});
  }
  return dumpJson(json{{"session", sessionMeta(*session)},
                       {"summary", summaryJson(*metrics)},
                       {"movements", movements},
                       {"measures", json::parse(measureCatalogueJson())}});
}

std::string progressJson(Storage& storage, double sinceUnix_s, double untilUnix_s) {
  json sessions = json::array();
  for (const ProgressRow& row : storage.progress(sinceUnix_s, untilUnix_s)) {
    json entry = sessionMeta(row.session);
    entry["metrics"] = summaryJson(row.metrics);
    sessions.push_back(entry);
  }
  // Adherence: the calendar days (UTC) with a recorded session in the 30 and 90 days before
  // `until`, whatever became of the session's processing.
  constexpr double kDay_s = 86400.0;
  std::vector<std::string> days;
  for (const SessionInfo& s : storage.sessions(untilUnix_s - 90 * kDay_s, 1000)) {
    if (!(s.startedUnix_s < untilUnix_s)) continue;
    const std::string day = dayOf(s.startedAt);
    if (std::find(days.begin(), days.end(), day) == days.end()) days.push_back(day);
  }
  std::sort(days.begin(), days.end());
  const std::string from30 = dayOf(isoUtc(untilUnix_s - 30 * kDay_s));
  int last30 = 0;
  for (const std::string& day : days) last30 += day >= from30;
  return dumpJson(json{{"since", isoUtc(sinceUnix_s)},
                       {"until", isoUtc(untilUnix_s)},
                       {"sessions", sessions},
                       {"measures", json::parse(measureCatalogueJson())},
                       {"adherence",
                        {{"session_days", days},
                         {"days_with_session_last_30", last30},
                         {"days_with_session_last_90", days.size()}}}});
}

double nowUnixSeconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

bool parseSessionId(const std::string& text, int64_t& id) {
  if (text.empty() || text.size() > 18) return false;
  int64_t value = 0;
  for (char c : text) {
    if (c < '0' || c > '9') return false;
    value = value * 10 + (c - '0');
  }
  if (value <= 0) return false;
  id = value;
  return true;
}

bool parseLimit(const std::string& text, int& limit) {
  int64_t value = 0;
  if (!parseSessionId(text, value) || value > 1000) return false;
  limit = static_cast<int>(value);
  return true;
}

std::string metricsText(const StatusSnapshot& s, Storage* storage, const HttpCounters& http) {
  std::string out;
  appendMetric(out, "armcap_up", "gauge", "1 while armcapd runs");
  appendSample(out, "armcap_up", 1);
  appendMetric(out, "armcap_uptime_seconds", "gauge", "Seconds since armcapd started");
  appendSample(out, "armcap_uptime_seconds", s.uptime_s);
  appendMetric(out, "armcap_state", "gauge", "1 for the current appliance state");
  for (const char* state : {"idle", "recording", "processing", "fault"})
    appendSample(out, std::string("armcap_state{state=\"") + state + "\"}", s.state == state);
  appendMetric(out, "armcap_frames_captured_total", "counter", "Frames the camera delivered");
  appendSample(out, "armcap_frames_captured_total", static_cast<double>(s.framesCaptured));
  appendMetric(out, "armcap_samples_dropped_total", "counter",
               "Samples lost because the database writer queue was full");
  appendSample(out, "armcap_samples_dropped_total", static_cast<double>(s.samplesDropped));
  appendMetric(out, "armcap_frames_wrong_size_total", "counter",
               "Frames dropped because their size differs from the camera's intrinsics");
  appendSample(out, "armcap_frames_wrong_size_total", static_cast<double>(s.framesWrongSize));
  appendMetric(out, "armcap_frames_garbage_depth_total", "counter",
               "Frames whose depth was noise: tracked in the image, no 3D positions");
  appendSample(out, "armcap_frames_garbage_depth_total", static_cast<double>(s.framesGarbageDepth));
  appendMetric(out, "armcap_camera_ok", "gauge", "1 while the camera streams");
  appendSample(out, "armcap_camera_ok", s.cameraOk);
  appendMetric(out, "armcap_storage_ok", "gauge", "1 while the database accepts writes");
  appendSample(out, "armcap_storage_ok", s.storageOk);
  appendMetric(out, "armcap_job_queue_length", "gauge", "Processing jobs queued or running");
  appendSample(out, "armcap_job_queue_length", s.queue);

  // Detection rates and job durations come from the reports of the newest processed sessions:
  // the job's stage timings are what the nightly window has to fit.
  appendMetric(out, "armcap_marker_present_fraction", "gauge",
               "Fraction of frames each marker was seen in, newest processed session");
  double jobSum_s = 0;
  int jobCount = 0;
  bool detectionWritten = false;
  const std::vector<SessionInfo> recent =
      storage ? storage->sessions(0, 20) : std::vector<SessionInfo>{};
  for (const SessionInfo& session : recent) {
    if (session.state != SessionState::Done) continue;
    const auto report = parsedReport(*storage, session.id);
    if (!report) continue;
    if (!detectionWritten) {
      const json present =
          report->value("input", json::object()).value("present_fraction", json::object());
      for (const auto& [marker, fraction] : present.items())
        if (fraction.is_number())
          appendSample(out, "armcap_marker_present_fraction{marker=\"" + marker + "\"}",
                       fraction.get<double>());
      detectionWritten = true;
    }
    // timings_s.total is the whole run's (its steps plus what none covers); a report
    // without it (older armcap) gets the sum of its steps.
    const json timings = report->value("timings_s", json::object());
    double total_s = 0;
    if (timings.contains("total") && timings["total"].is_number()) {
      total_s = timings["total"].get<double>();
    } else {
      for (const auto& [stage, seconds] : timings.items())
        if (seconds.is_number()) total_s += seconds.get<double>();
    }
    jobSum_s += total_s;
    ++jobCount;
  }
  appendMetric(out, "armcap_job_duration_seconds", "summary",
               "Processing time of the newest (up to 20) processed sessions");
  appendSample(out, "armcap_job_duration_seconds_sum", jobSum_s);
  appendSample(out, "armcap_job_duration_seconds_count", jobCount);

  appendMetric(out, "armcap_http_requests_total", "counter", "HTTP requests answered, by status");
  for (const auto& [code, count] : http.requestsByStatus)
    appendSample(out, "armcap_http_requests_total{code=\"" + std::to_string(code) + "\"}",
                 static_cast<double>(count));
  appendMetric(out, "armcap_http_unauthorized_total", "counter",
               "Requests refused for a missing or wrong token");
  appendSample(out, "armcap_http_unauthorized_total", static_cast<double>(http.unauthorized));
  return out;
}

}  // namespace armcap::daemon::api
