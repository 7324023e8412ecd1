// The API's answers as text: JSON views of the status and the database, Prometheus metrics.
// Private to daemon/api; pure functions over values and one Storage connection.
#pragma once

#include <armcap/daemon/appliance.h>
#include <armcap/daemon/storage.h>

#include <cstdint>
#include <map>
#include <optional>
#include <string>

namespace armcap::daemon::api {

/// {"error": error, "detail": detail} (daemon/daemon.md "Errors").
std::string errorJson(const std::string& error, const std::string& detail);

/// GET /api/v1/status.
std::string statusJson(const StatusSnapshot& status);

/// GET /api/v1/calibration's 404 detail on a box never calibrated.
inline constexpr const char* kNoCalibration =
    "no calibration: sessions run on the default mounting (mounting assumed (not calibrated)); "
    "stand the calibration sheet on the seat and hold the button 3 s, or POST "
    "/api/v1/calibration";

/// GET /api/v1/sessions: newest first, each with its quality summary from report.json.
std::string sessionsJson(Storage& storage, double sinceUnix_s, int limit);

/// GET /api/v1/sessions?changed_after=N: the sessions whose change number is above N, in
/// change order, each as in sessionsJson (the hub's pull feed).
std::string changedSessionsJson(Storage& storage, int64_t changedAfter, int limit);

/// Samples per page of GET /api/v1/sessions/{id}/samples: its default and largest limit.
inline constexpr int kSamplesPageDefault = 10000;
inline constexpr int kSamplesPageMax = 50000;

/// GET /api/v1/sessions/{id}/samples: at most `limit` captured samples after frame
/// afterFrame, as rows under named columns (frame, times, per marker image position,
/// camera-frame position and tracker state, the simulator's truth), and next_after_frame:
/// the last row's frame when the page is full (ask again from there), else null. nullopt when
/// the session does not exist.
std::optional<std::string> sessionSamplesJson(Storage& storage, int64_t sessionId,
                                              int64_t afterFrame, int limit);

/// GET /api/v1/sessions/{id}: metadata, report, per-joint summary (range of motion and peak
/// velocity, as the job stored them) and the series the dashboard plots (angles and the hand's path). nullopt when
/// the session does not exist.
std::optional<std::string> sessionDetailJson(Storage& storage, int64_t sessionId);

/// GET /api/v1/sessions/{id}/metrics: the session's movements, their measures, the
/// summary (medians and smallest real differences) and each measure's unit. nullopt when
/// the session does not exist or has no metrics, with the reason in missingReason.
std::optional<std::string> sessionMetricsJson(Storage& storage, int64_t sessionId,
                                              std::string& missingReason);

/// GET /api/v1/progress: every session with metrics started in [since, until), oldest
/// first, with its summary, and the adherence (days with a session) before `until`.
std::string progressJson(Storage& storage, double sinceUnix_s, double untilUnix_s);

/// CLOCK_REALTIME, seconds since the epoch: progress's default `until`.
double nowUnixSeconds();

/// A positive decimal session id ("12"); false for anything else.
bool parseSessionId(const std::string& text, int64_t& id);

/// A limit in [1, 1000] written as a plain decimal integer; false otherwise.
bool parseLimit(const std::string& text, int& limit);

/// Counters the server keeps for /metrics.
struct HttpCounters {
  std::map<int, uint64_t> requestsByStatus;  ///< HTTP status -> requests answered
  uint64_t unauthorized = 0;
};

/// GET /metrics: Prometheus text exposition format 0.0.4. storage null (the database is
/// refused or failing): the status and HTTP metrics only, without the per-session ones.
std::string metricsText(const StatusSnapshot& status, Storage* storage, const HttpCounters& http);

}  // namespace armcap::daemon::api
