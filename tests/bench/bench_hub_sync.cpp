// bench_hub_sync: armcap-hub's pull of a clinic, over real HTTP into a real PostgreSQL. 50
// fake kiosks on loopback answer the endpoints and JSON of armcapd's REST API that the hub
// reads (daemon/daemon.md; the session list by change number, samples in pages, the
// session's detail and metrics, the status, the acknowledgement), each with a year of daily
// 10-minute sessions at 30 Hz generated on the fly from the session's number: no answer is
// held in memory beyond the request. The hub's own pull code (pullKiosk, as `armcap-hub
// --once` calls it) then runs the first full sync, one new session per kiosk and the
// nightly incremental sync, a pull with nothing new, and the patient-progress query
// (HubDatabase::patientJson, the dashboard's). Prints times, rows/s, bytes over HTTP, CPU
// (the hub's thread and the fake kiosks' answers; PostgreSQL's is the rest of the wall
// time), peak memory, the database's size and each table's.
//
//   tests/hub/test_postgres.sh start DIR
//   ARMCAP_TEST_POSTGRES=DIR bench_hub_sync [--kiosks N] [--days N] [--samples N] [--runs N]
//
// --days: sessions per kiosk before the nightly one (365); --samples: samples per session
// (18000 = 10 minutes at 30 Hz). A year at full length does not fit a development machine
// (18250 sessions x ~6 MB); fewer days give the per-session figures and the extrapolation,
// shorter sessions the costs that grow with the number of sessions alone.
#include "../hub/test_postgres.h"

#include <armcap/algo/metrics.h>
#include <armcap/algo/types.h>
#include <armcap/daemon/formats.h>
#include <armcap/daemon/hub/hub_database.h>
#include <armcap/daemon/hub/hub_puller.h>
#include <armcap/daemon/log.h>
#include <armcap/daemon/storage.h>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

using namespace armcap::test;
using armcap::daemon::HubConfig;
using armcap::daemon::HubDatabase;
using armcap::daemon::HubKiosk;
using armcap::daemon::PullOutcome;
using json = nlohmann::json;

namespace {

constexpr double kRate_Hz = 30.0;
constexpr double kDay_s = 86400.0;
constexpr double kPi = 3.14159265358979323846;
constexpr double kMovementEvery_s = 10.0;  // one reach (a movement of metrics.json) per 10 s
constexpr double kTrustSpanEvery_s = 10.0;  // one bridged span of a joint's angles per 10 s

double threadCpu_s() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// A deterministic uniform number in [0, 1) for (seed, index): any page of any session can be
// generated alone, in any order, with the same values every time.
double uniform(uint64_t seed, uint64_t index) {
  uint64_t z = seed * 0x9E3779B97F4A7C15ull + index + 0x632BE59BD9B4E019ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

// JSON has no NaN: a value the kiosk does not have is null (as armcapd answers).
json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// What the fake kiosks sent and received, and the CPU their answers took.
struct Traffic {
  std::atomic<int64_t> requests{0};
  std::atomic<int64_t> bytesOut{0};  // response bodies
  std::atomic<int64_t> bytesIn{0};   // request bodies (the acknowledgements)
  std::atomic<int64_t> cpu_ns{0};    // building the answers (JSON generation and dump)
};

struct TrafficSnapshot {
  int64_t requests, bytesOut, bytesIn;
  double cpu_s;
  static TrafficSnapshot of(const Traffic& t) {
    return {t.requests.load(), t.bytesOut.load(), t.bytesIn.load(), 1e-9 * static_cast<double>(t.cpu_ns.load())};
  }
  TrafficSnapshot operator-(const TrafficSnapshot& o) const {
    return {requests - o.requests, bytesOut - o.bytesOut, bytesIn - o.bytesIn, cpu_s - o.cpu_s};
  }
};

// One kiosk: armcapd's answers for sessions 1..sessionCount(), session n started on day n
// of the clinic's calendar (firstDay_s + (n - 1) days, in the morning), all processed.
class FakeKiosk {
 public:
  FakeKiosk(int index, int sessions, int samplesPerSession, double firstDay_s, std::string token,
            Traffic& traffic)
      : index_(index), samples_(samplesPerSession), firstDay_s_(firstDay_s),
        token_(std::move(token)), traffic_(traffic), sessions_(sessions) {
    char id[40];
    std::snprintf(id, sizeof id, "%08x-f00d-4000-8000-000000000000", index_);
    databaseId_ = id;
    // Two workers (the hub keeps one connection per kiosk), keep-alive as long as the hub
    // wants it, no Nagle delay (26 ms per keep-alive request otherwise).
    server_.new_task_queue = [] { return new httplib::ThreadPool(2); };
    server_.set_keep_alive_max_count(1000000);
    server_.set_tcp_nodelay(true);
    route(R"(/api/v1/sessions)", [this](const httplib::Request& req) { return list(req); });
    route(R"(/api/v1/sessions/(\d+)/samples)", [this](const httplib::Request& req) { return samplesPage(req); });
    route(R"(/api/v1/sessions/(\d+)/metrics)", [this](const httplib::Request& req) { return metrics(req); });
    route(R"(/api/v1/sessions/(\d+))", [this](const httplib::Request& req) { return detail(req); });
    route(R"(/api/v1/status)", [this](const httplib::Request&) { return Answer{200, status()}; });
    server_.Post("/api/v1/sessions/acknowledge", [this](const httplib::Request& req, httplib::Response& res) {
      answer(req, res, [&] { return acknowledge(req); });
    });
    port_ = server_.bind_to_any_port("127.0.0.1");
    if (port_ <= 0) throw std::runtime_error("fake kiosk " + std::to_string(index_) + ": cannot bind a loopback port");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
    while (!server_.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ~FakeKiosk() {
    server_.stop();
    thread_.join();
  }
  FakeKiosk(const FakeKiosk&) = delete;
  FakeKiosk& operator=(const FakeKiosk&) = delete;

  int port() const { return port_; }
  /// The next day's session, recorded and processed.
  void addSession() { ++sessions_; }
  int sessionCount() const { return sessions_.load(); }

 private:
  struct Answer {
    int status;
    std::string body;
  };

  template <typename Make>
  void answer(const httplib::Request& req, httplib::Response& res, Make make) {
    const double cpuStart = threadCpu_s();
    const Answer a = req.get_header_value("Authorization") == "Bearer " + token_
                         ? make()
                         : Answer{401, error("unauthorized", "a valid bearer token is needed")};
    res.status = a.status;
    res.set_content(a.body, "application/json");
    traffic_.requests += 1;
    traffic_.bytesOut += static_cast<int64_t>(a.body.size());
    traffic_.bytesIn += static_cast<int64_t>(req.body.size());
    traffic_.cpu_ns += static_cast<int64_t>(1e9 * (threadCpu_s() - cpuStart));
  }

  template <typename Handler>
  void route(const char* pattern, Handler handler) {
    server_.Get(pattern, [this, handler](const httplib::Request& req, httplib::Response& res) {
      answer(req, res, [&] { return handler(req); });
    });
  }

  static std::string error(const std::string& what, const std::string& detail) {
    return json{{"error", what}, {"detail", detail}}.dump();
  }

  // The session number of a /api/v1/sessions/N... path, 0 when it is not one held.
  int64_t sessionOf(const httplib::Request& req) const {
    const int64_t id = std::stoll(req.matches[1].str());
    return id >= 1 && id <= sessions_.load() ? id : 0;
  }
  uint64_t seed(int64_t session) const { return static_cast<uint64_t>(index_) << 32 | static_cast<uint64_t>(session); }
  double startedUnix_s(int64_t session) const {
    return firstDay_s_ + static_cast<double>(session - 1) * kDay_s + 7 * 3600 +
           std::floor(uniform(seed(session), 0) * 4 * 3600);
  }
  std::string uid(int64_t session) const {
    char text[40];
    std::snprintf(text, sizeof text, "%08x-%04x-4000-8000-%012llx", index_, 0xa5,
                  static_cast<unsigned long long>(session));
    return text;
  }

  // The session as armcapd's sessionMeta() writes it.
  json meta(int64_t session) const {
    return {{"id", session},
            {"uid", uid(session)},
            {"state", "done"},
            {"started_at", armcap::daemon::isoUtc(startedUnix_s(session))},
            {"duration_s", static_cast<double>(samples_) / kRate_Hz},
            {"samples", samples_},
            {"end_reason", "button"},
            {"cut_short", false},
            {"camera", "openni2: PrimeSense Carmine 1.09"},
            {"change", 2 * session},  // recorded (change 2n-1), then processed (2n)
            {"samples_removed", false},
            {"mounting",
             {{"source", "gravity"},
              {"tilt_deg", 18.0 + uniform(seed(session), 1)},
              {"roll_deg", uniform(seed(session), 2) - 0.5},
              {"camera_moved", false}}}};
  }

  // The list's per-session quality summary (armcapd's qualitySummary of report.json).
  json quality(int64_t session) const {
    const uint64_t s = seed(session);
    return {{"measured_rate_Hz", 29.97},
            {"present_fraction", {{"shoulder", 0.99 - 0.02 * uniform(s, 3)}, {"elbow", 0.98 - 0.03 * uniform(s, 4)}, {"hand", 0.97 - 0.05 * uniform(s, 5)}}},
            {"ik_status", "converged"},
            {"residuals_mm", {{"median", 4 + uniform(s, 6)}, {"p95", 11 + 3 * uniform(s, 7)}}},
            {"estimated_fraction", 0.02 + 0.02 * uniform(s, 8)},
            {"tracking", {{"shoulder", {{"detected", 0.2}, {"tracked", 0.79}}}, {"elbow", {{"detected", 0.2}, {"tracked", 0.78}}}, {"hand", {{"detected", 0.3}, {"tracked", 0.67}}}}},
            {"measured_fraction", {{"shoulder_flexion", 0.97}, {"shoulder_abduction", 0.97}, {"shoulder_rotation", 0.95}, {"elbow_flexion", 0.96}}}};
  }

  Answer list(const httplib::Request& req) const {
    const int64_t after = std::stoll(req.get_param_value("changed_after").empty() ? "0" : req.get_param_value("changed_after"));
    const int limit = req.has_param("limit") ? std::stoi(req.get_param_value("limit")) : 100;
    json sessions = json::array();
    // Session n is listed at change 2n: the first with a change above `after`, in order.
    for (int64_t n = after / 2 + 1; n <= sessions_.load() && static_cast<int>(sessions.size()) < limit; ++n) {
      json entry = meta(n);
      entry["quality"] = quality(n);
      sessions.push_back(std::move(entry));
    }
    return {200, json{{"database_id", databaseId_}, {"sessions", sessions}}.dump()};
  }

  // The reaching arm at sample k: an overhead reach every kMovementEvery_s, seen by a camera
  // 1.8 m away; every 40th frame or so a marker is lost (null, state 0).
  struct Pose {
    double angle_deg[4];
    double marker_m[3][3];
  };
  Pose pose(uint64_t s, int64_t k) const {
    const double t = static_cast<double>(k) / kRate_Hz;
    const double phase = 2 * kPi * t / kMovementEvery_s;
    Pose p{};
    p.angle_deg[0] = 50 - 45 * std::cos(phase) + 0.5 * uniform(s, 10 * k + 1);
    p.angle_deg[1] = 20 + 8 * std::sin(phase) + 0.5 * uniform(s, 10 * k + 2);
    p.angle_deg[2] = 5 + 3 * std::sin(0.5 * phase) + 0.5 * uniform(s, 10 * k + 3);
    p.angle_deg[3] = 70 - 40 * std::cos(phase) + 0.5 * uniform(s, 10 * k + 4);
    const double flexion = p.angle_deg[0] * kPi / 180, elbow = p.angle_deg[3] * kPi / 180;
    const double shoulder[3] = {0.21, 0.12, 1.8};
    const double upper = 0.30, fore = 0.27;
    for (int c = 0; c < 3; ++c) p.marker_m[0][c] = shoulder[c] + 0.002 * (uniform(s, 10 * k + 5 + c) - 0.5);
    p.marker_m[1][0] = p.marker_m[0][0];
    p.marker_m[1][1] = p.marker_m[0][1] + upper * std::cos(flexion);
    p.marker_m[1][2] = p.marker_m[0][2] - upper * std::sin(flexion);
    p.marker_m[2][0] = p.marker_m[1][0] + 0.02;
    p.marker_m[2][1] = p.marker_m[1][1] + fore * std::cos(flexion + elbow);
    p.marker_m[2][2] = p.marker_m[1][2] - fore * std::sin(flexion + elbow);
    return p;
  }

  // GET /api/v1/sessions/N/samples?after_frame=F&limit=L: armcapd's sessionSamplesJson.
  Answer samplesPage(const httplib::Request& req) const {
    const int64_t session = sessionOf(req);
    if (session == 0) return {404, error("not found", "no session " + req.matches[1].str())};
    const int64_t first = req.has_param("after_frame") ? std::stoll(req.get_param_value("after_frame")) + 1 : 0;
    const int limit = req.has_param("limit") ? std::stoi(req.get_param_value("limit")) : 10000;
    json columns = {"frame", "device_time_s", "host_time_s"};
    for (const char* marker : {"shoulder", "elbow", "hand"})
      for (const char* field : {"u_px", "v_px", "x_m", "y_m", "z_m", "state"})
        columns.push_back(std::string(marker) + "_" + field);
    for (const char* joint : armcap::algo::kJointNames) columns.push_back(std::string("truth_") + joint + "_deg");
    const uint64_t s = seed(session);
    const double started = startedUnix_s(session);
    json rows = json::array();
    const int64_t end = std::min<int64_t>(samples_, first + limit);
    for (int64_t k = first; k < end; ++k) {
      const Pose p = pose(s, k);
      const double deviceTime = static_cast<double>(k) / kRate_Hz + 1e-4 * uniform(s, 10 * k + 8);
      json row = {k, 5000.0 + deviceTime, started + deviceTime + 0.012};
      for (int m = 0; m < 3; ++m) {
        const bool lost = uniform(s, 10 * k + 9 + static_cast<uint64_t>(m) * 7919) < 0.025;
        const double* x = p.marker_m[m];
        const double u = 319.5 + 525 * x[0] / x[2], v = 239.5 - 525 * x[1] / x[2];
        for (double value : {u, v, x[0], x[1], x[2]}) row.push_back(lost ? json(nullptr) : number(value));
        row.push_back(lost ? 0 : (k % 30 == 0 ? 1 : 2));
      }
      for (int j = 0; j < 4; ++j) row.push_back(nullptr);  // a real camera: no simulator truth
      rows.push_back(std::move(row));
    }
    const json next = end - first == limit && end > first ? json(end - 1) : json(nullptr);
    return {200, json{{"session", meta(session)}, {"columns", columns}, {"rows", rows}, {"next_after_frame", next}}.dump()};
  }

  // Per joint, the bridged spans of the session (report.json's angle_trust).
  json trustIntervals(uint64_t s, int joint) const {
    json intervals = json::array();
    const double duration = static_cast<double>(samples_) / kRate_Hz;
    for (double at = 0; at + kTrustSpanEvery_s <= duration; at += kTrustSpanEvery_s) {
      const double start = at + 8 * uniform(s, static_cast<uint64_t>(at * 10) + 100 + static_cast<uint64_t>(joint));
      const int n = 2 + static_cast<int>(8 * uniform(s, static_cast<uint64_t>(at * 10) + 200 + static_cast<uint64_t>(joint)));
      intervals.push_back({{"start_s", start}, {"end_s", start + (n - 1) / kRate_Hz},
                           {"first_sample", static_cast<int64_t>(start * kRate_Hz)}, {"samples", n},
                           {"trust", "bridged"}});
    }
    return intervals;
  }

  // report.json as the offline chain writes it, with the sections that grow with the session
  // (angle_trust's spans) at the session's length and the fixed ones in their usual size.
  json report(int64_t session) const {
    const uint64_t s = seed(session);
    json trust = json::object();
    for (int j = 0; j < 4; ++j) {
      const json intervals = trustIntervals(s, j);
      int bridged = 0;
      for (const json& i : intervals) bridged += i["samples"].get<int>();
      trust[armcap::algo::kJointNames[j]] = {
          {"intervals", intervals},
          {"samples", {{"bridged", bridged}, {"constrained", 0}, {"measured", samples_ - bridged}, {"not_estimated", 0}, {"not_observable", 0}}}};
    }
    json rom = json::object();
    for (int j = 0; j < 4; ++j)
      rom[armcap::algo::kJointNames[j]] = {{"min_deg", 5 + uniform(s, 300 + j)}, {"max_deg", 95 + 10 * uniform(s, 310 + j)}, {"range_deg", 90 + 10 * uniform(s, 320 + j)}};
    return {{"armcap_version", "0.9.0"},
            {"angle_trust", trust},
            {"input", {{"samples", samples_}, {"measured_rate_Hz", 29.97}, {"duration_s", samples_ / kRate_Hz},
                       {"present_fraction", {{"shoulder", 0.99}, {"elbow", 0.98}, {"hand", 0.97}}}}},
            {"gap_filling", {{"method", "pchip"}, {"max_gap_s", 0.5}, {"filled_samples", {{"shoulder", 120}, {"elbow", 240}, {"hand", 410}}}, {"unfilled_gaps", 3}}},
            {"ik", {{"status", "converged"}, {"samples", samples_}, {"estimated_samples", samples_ / 40}, {"windows", samples_ / 30},
                    {"residuals_mm", {{"median", 4 + uniform(s, 330)}, {"p95", 11 + 3 * uniform(s, 331)}, {"max", 30 + 10 * uniform(s, 332)}}},
                    {"iterations", {{"median", 14}, {"max", 61}}}, {"objective", 1234.5 * (1 + uniform(s, 333))}}},
            {"range_of_motion", rom},
            {"resampled", {{"rate_Hz", 30.0}, {"samples", samples_}}},
            {"segment_lengths", {{"upper_arm_m", {{"measured", 0.301}, {"used", 0.3}, {"spread", 0.004}}}, {"forearm_m", {{"measured", 0.268}, {"used", 0.27}, {"spread", 0.005}}}}},
            {"settings", {{"filter", {{"kind", "butterworth"}, {"order", 4}, {"cutoff_Hz", 6.0}}}, {"ik", {{"window", 30}, {"rate_limit_deg_s", 400}, {"smoothness", 0.01}}}, {"metrics", {{"velocity_threshold_deg_s", 20}, {"min_movement_s", 0.5}}}}},
            {"subject", {{"side", "right"}, {"upper_arm_length_m", 0.3}, {"forearm_length_m", 0.27}, {"height_m", 1.7}, {"mass_kg", 72}}},
            {"subject_source", "the kiosk's configured subject"},
            {"timings_s", {{"read", 0.4}, {"gap_fill", 0.1}, {"filter", 0.05}, {"ik", 148.0 + 10 * uniform(s, 334)}, {"metrics", 0.3}, {"write", 0.6}}},
            {"tracking", {{"markers", {{"shoulder", {{"detected", 0.2}, {"tracked", 0.79}}}, {"elbow", {{"detected", 0.2}, {"tracked", 0.78}}}, {"hand", {{"detected", 0.3}, {"tracked", 0.67}}}}}, {"lost_events", 41}}}};
  }

  // GET /api/v1/sessions/N: armcapd's sessionDetailJson (angles at the samples' rate and the
  // hand's path, which the hub does not store but receives).
  Answer detail(const httplib::Request& req) const {
    const int64_t session = sessionOf(req);
    if (session == 0) return {404, error("not found", "no session " + req.matches[1].str())};
    const uint64_t s = seed(session);
    json out = {{"session", meta(session)}};
    out["session"]["subject"] = {{"side", "right"}, {"upper_arm_length_m", 0.3}, {"forearm_length_m", 0.27},
                                 {"height_m", 1.7}, {"mass_kg", 72.0}, {"sex", "female"}};
    const json rep = report(session);
    out["report"] = rep;
    out["quality"] = quality(session);
    json joints = json::array();
    for (int j = 0; j < 4; ++j)
      joints.push_back({{"joint", armcap::algo::kJointNames[j]}, {"min_deg", 5 + uniform(s, 300 + j)},
                        {"max_deg", 95 + 10 * uniform(s, 310 + j)}, {"range_deg", 90 + 10 * uniform(s, 320 + j)},
                        {"peak_velocity_deg_s", 120 + 30 * uniform(s, 340 + j)}});
    out["joints"] = joints;
    json times = json::array(), angles = json::object(), hx = json::array(), hy = json::array(), hz = json::array();
    for (const char* joint : armcap::algo::kJointNames) angles[joint] = json::array();
    for (int64_t k = 0; k < samples_; ++k) {
      const Pose p = pose(s, k);
      times.push_back(static_cast<double>(k) / kRate_Hz);
      for (int j = 0; j < 4; ++j) angles[armcap::algo::kJointNames[j]].push_back(p.angle_deg[j]);
      hx.push_back(p.marker_m[2][0] - p.marker_m[0][0]);
      hy.push_back(p.marker_m[2][1] - p.marker_m[0][1]);
      hz.push_back(p.marker_m[0][2] - p.marker_m[2][2]);
    }
    json spans = json::object();
    for (int j = 0; j < 4; ++j) {
      json list = json::array();
      for (const json& i : rep["angle_trust"][armcap::algo::kJointNames[j]]["intervals"])
        list.push_back({{"start_s", i["start_s"]}, {"end_s", i["end_s"]}, {"trust", i["trust"]}});
      spans[armcap::algo::kJointNames[j]] = list;
    }
    out["series"] = {{"time_s", times}, {"angles_deg", angles}, {"trust", spans},
                     {"hand_m", {{"time_s", times}, {"x", hx}, {"y", hy}, {"z", hz}}}};
    out["files"] = {"angles.csv", "angles.mot", "markers.trc", "report.json", "metrics.json"};
    return {200, out.dump()};
  }

  // GET /api/v1/sessions/N/metrics: armcapd's sessionMetricsJson, every measure of
  // algo/metrics per movement.
  Answer metrics(const httplib::Request& req) const {
    const int64_t session = sessionOf(req);
    if (session == 0) return {404, error("not found", "no session " + req.matches[1].str())};
    const uint64_t s = seed(session);
    const int count = std::max(1, static_cast<int>(samples_ / kRate_Hz / kMovementEvery_s));
    json movements = json::array();
    std::vector<std::vector<double>> values(armcap::algo::kMeasureCount);
    for (int i = 0; i < count; ++i) {
      const bool measured = i % 12 != 11;  // about one reach in 12 overlaps a hidden marker
      json measures = nullptr;
      if (measured) {
        measures = json::object();
        for (int m = 0; m < armcap::algo::kMeasureCount; ++m) {
          const double v = 10.0 * (m + 1) * (1 + 0.1 * uniform(s, 1000 + 100 * static_cast<uint64_t>(i) + m));
          values[m].push_back(v);
          measures[armcap::algo::measureInfo(static_cast<armcap::algo::Measure>(m)).name] = v;
        }
      }
      movements.push_back({{"index", i + 1}, {"start_s", i * kMovementEvery_s + 1},
                           {"end_s", i * kMovementEvery_s + 1 + 4 + uniform(s, 900 + i)},
                           {"status", measured ? "measured" : "unreliable_samples"}, {"measures", measures}});
    }
    json median = json::object(), srd = json::object(), noise = json::object(), defined = json::object();
    const int measuredCount = static_cast<int>(values[0].size());
    for (int m = 0; m < armcap::algo::kMeasureCount; ++m) {
      std::vector<double>& v = values[m];
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      const char* name = armcap::algo::measureInfo(static_cast<armcap::algo::Measure>(m)).name;
      median[name] = v.empty() ? json(nullptr) : json(v[v.size() / 2]);
      srd[name] = 0.5 * (m + 1);
      noise[name] = false;
      defined[name] = measuredCount;
    }
    const json summary = {{"status", "ok"}, {"reliable_fraction", 0.95 + 0.04 * uniform(s, 950)},
                          {"movements", count}, {"measured_movements", measuredCount},
                          {"median", median}, {"smallest_real_difference", srd},
                          {"within_noise", noise}, {"defined_movements", defined}};
    return {200, json{{"session", meta(session)}, {"summary", summary}, {"movements", movements},
                      {"measures", json::parse(armcap::daemon::measureCatalogueJson())}}
                     .dump()};
  }

  std::string status() const {
    return json{{"state", "idle"}, {"fault", ""},
                {"leds", {{"ready", true}, {"recording", false}, {"processing", false}, {"fault", false}}},
                {"queue", 0}, {"version", "0.9.0"}, {"uptime_s", 86400.0 * 3},
                {"camera", {{"ok", true}, {"description", "openni2: PrimeSense Carmine 1.09"}}},
                {"storage", {{"ok", true}, {"error", ""}}},
                {"frames_captured", 18000LL * sessions_.load()}, {"samples_dropped", 0},
                {"frames_wrong_size", 0}, {"frames_garbage_depth", 0}, {"session", nullptr},
                {"mounting", {{"calibrated", true}, {"kind", "gravity"}, {"source", "accelerometer"},
                              {"status", "ok"}, {"camera_check", {{"status", "ok"}, {"moved", false}}}}}}
        .dump();
  }

  Answer acknowledge(const httplib::Request& req) const {
    const json body = json::parse(req.body, nullptr, false);
    if (!body.is_object() || !body.contains("sessions") || !body["sessions"].is_array())
      return {400, error("bad request", "expected {\"sessions\": [{\"uid\": \"UUID\", \"samples\": N}, ...]}")};
    json recorded = json::array(), refused = json::array();
    for (const json& entry : body["sessions"]) {
      const std::string u = entry.is_object() ? entry.value("uid", "") : "";
      const int64_t session = u.size() == 36 && u.compare(0, 13, uid(1), 0, 13) == 0
                                  ? std::strtoll(u.c_str() + 24, nullptr, 16) : 0;
      if (session >= 1 && session <= sessions_.load() && u == uid(session) &&
          entry.value("samples", int64_t{-1}) == samples_)
        recorded.push_back(u);
      else
        refused.push_back({{"uid", u}, {"reason", "not a session of this kiosk with all its samples"}});
    }
    return {200, json{{"acknowledged", recorded}, {"refused", refused}}.dump()};
  }

  const int index_;
  const int64_t samples_;
  const double firstDay_s_;
  const std::string token_;
  Traffic& traffic_;
  std::atomic<int> sessions_;
  std::string databaseId_;
  httplib::Server server_;
  std::thread thread_;
  int port_ = 0;
};

// One pass over every kiosk, as `armcap-hub --once` makes it.
struct SyncResult {
  double wall_s = 0, hubCpu_s = 0;
  int sessions = 0, failures = 0;
  std::string firstError;
  TrafficSnapshot traffic{};
};

SyncResult syncAll(HubDatabase& database, const HubConfig& config, Traffic& traffic) {
  SyncResult r;
  const TrafficSnapshot before = TrafficSnapshot::of(traffic);
  const double cpuStart = threadCpu_s();
  const auto start = std::chrono::steady_clock::now();
  database.closeInterruptedPulls();
  for (const HubKiosk& kiosk : config.kiosks) {
    database.registerKiosk(kiosk);
    const PullOutcome o = armcap::daemon::pullKiosk(database, config, kiosk, "demand", nullptr);
    r.sessions += o.sessionsStored;
    if (!o.ok) {
      ++r.failures;
      if (r.firstError.empty()) r.firstError = kiosk.name + ": " + o.error;
    }
  }
  r.wall_s = seconds(start);
  r.hubCpu_s = threadCpu_s() - cpuStart;
  r.traffic = TrafficSnapshot::of(traffic) - before;
  return r;
}

double mb(double bytes) { return bytes / 1e6; }

void printSync(const char* what, const SyncResult& r, int64_t rowsPerSession) {
  const double rows = static_cast<double>(r.sessions) * static_cast<double>(rowsPerSession);
  // The hub waits for each answer: the kiosks' time making them is on the wall clock, and a
  // real armcapd's would be too (its SQLite reads instead of generation).
  std::printf("%-20s %7.1f s (%5.1f s without the kiosks' answers), %5d sessions, %7.1f ms each,"
              " %7.0f rows/s, %8.1f MB over HTTP in %lld requests; CPU: hub thread %.1f s,"
              " kiosks' answers %.1f s\n",
              what, r.wall_s, r.wall_s - r.traffic.cpu_s, r.sessions,
              r.sessions ? 1e3 * r.wall_s / r.sessions : 0.0, r.wall_s > 0 ? rows / r.wall_s : 0.0,
              mb(static_cast<double>(r.traffic.bytesOut + r.traffic.bytesIn)),
              static_cast<long long>(r.traffic.requests), r.hubCpu_s, r.traffic.cpu_s);
  if (r.failures) std::printf("  %d pulls FAILED, first: %s\n", r.failures, r.firstError.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  int kiosks = 50, days = 365, samples = 18000, runs = 9;
  for (int i = 1; i + 1 < argc; i += 2) {
    const int value = std::atoi(argv[i + 1]);
    if (std::strcmp(argv[i], "--kiosks") == 0) kiosks = std::clamp(value, 1, 200);
    else if (std::strcmp(argv[i], "--days") == 0) days = std::clamp(value, 1, 3650);
    else if (std::strcmp(argv[i], "--samples") == 0) samples = std::clamp(value, 30, 108000);
    else if (std::strcmp(argv[i], "--runs") == 0) runs = std::clamp(value, 1, 1000);
    else {
      std::fprintf(stderr, "bench_hub_sync: unknown option %s\n", argv[i]);
      return 2;
    }
  }
  if (argc % 2 == 0) {
    std::fprintf(stderr, "bench_hub_sync: %s needs a value\n", argv[argc - 1]);
    return 2;
  }
  const TestPostgres server = testPostgres();
  if (!server.skipped.empty() || !server.error.empty()) {
    std::fprintf(stderr, "bench_hub_sync: %s%s\n", server.skipped.c_str(), server.error.c_str());
    return 1;
  }
  armcap::daemon::setLogLevel(armcap::daemon::LogLevel::Warning);  // one info line per session otherwise

  const std::string conn = freshDatabase(server, "hub_bench_sync");
  const std::filesystem::path tokens =
      std::filesystem::temp_directory_path() / ("bench_hub_sync." + std::to_string(getpid()));
  std::filesystem::create_directories(tokens);
  const double today_s =
      std::floor(std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count() / kDay_s) * kDay_s;
  Traffic traffic;
  std::vector<std::unique_ptr<FakeKiosk>> fleet;
  HubConfig config;
  config.database = conn;
  for (int k = 1; k <= kiosks; ++k) {
    const std::string token = "bench-token-" + std::to_string(k) + "-" + std::to_string(uniform(k, 0));
    HubKiosk kiosk;
    kiosk.name = "k" + std::to_string(k);
    kiosk.patient = "Patient " + std::to_string(k);
    kiosk.tokenFile = (tokens / (kiosk.name + ".token")).string();
    std::ofstream(kiosk.tokenFile) << token << "\n";
    fleet.push_back(std::make_unique<FakeKiosk>(k, days, samples, today_s - days * kDay_s, token, traffic));
    kiosk.url = "http://127.0.0.1:" + std::to_string(fleet.back()->port());
    config.kiosks.push_back(kiosk);
  }

  // Each session's rows: its samples and angles (one per sample), 4 joint summaries,
  // 17 session measures, its movements and their measures.
  const int movements = std::max(1, static_cast<int>(samples / kRate_Hz / kMovementEvery_s));
  const int64_t rowsPerSession = 2LL * samples + 4 + armcap::algo::kMeasureCount + 1 + movements +
                                 (movements - movements / 12) * armcap::algo::kMeasureCount;
  std::printf("clinic: %d kiosks x %d daily sessions of %d samples (%.1f min at 30 Hz) = %d sessions,"
              " %lld rows each in the hub\n",
              kiosks, days, samples, samples / kRate_Hz / 60, kiosks * days, static_cast<long long>(rowsPerSession));
  HubDatabase database(conn);
  const auto databaseSize = [&] { return std::stod(queryValue(conn, "SELECT pg_database_size(current_database())")); };
  const double emptySize = databaseSize();  // the hub's tables, no rows
  const SyncResult first = syncAll(database, config, traffic);
  printSync("first full sync", first, rowsPerSession);
  const double sizeAfterFirst = databaseSize();

  for (auto& kiosk : fleet) kiosk->addSession();
  const SyncResult nightly = syncAll(database, config, traffic);
  printSync("nightly (1 new each)", nightly, rowsPerSession);
  const SyncResult idle = syncAll(database, config, traffic);
  printSync("nothing new", idle, rowsPerSession);

  // The patient-progress view of one patient (the dashboard's /api/patients/KIOSK).
  std::vector<double> ms;
  size_t progressBytes = 0;
  for (int i = 0; i < runs; ++i) {
    const auto start = std::chrono::steady_clock::now();
    progressBytes = database.patientJson("k1")->size();
    ms.push_back(1e3 * seconds(start));
  }
  std::sort(ms.begin(), ms.end());
  std::printf("patient progress (k1, %d sessions): median %.1f ms, max %.1f ms of %d, %zu bytes\n",
              days + 1, ms[ms.size() / 2], ms.back(), runs, progressBytes);

  // Everything the fake kiosks served is held, once.
  const int expected = kiosks * (days + 1);
  const int held = std::stoi(queryValue(conn, "SELECT count(*) FROM sessions"));
  const int64_t sampleRows = std::stoll(queryValue(conn, "SELECT count(*) FROM samples"));
  const int64_t angleRows = std::stoll(queryValue(conn, "SELECT count(*) FROM angles"));
  const bool complete = held == expected && sampleRows == int64_t{expected} * samples &&
                        angleRows == int64_t{expected} * samples &&
                        first.sessions + nightly.sessions == expected && idle.sessions == 0;
  std::printf("held: %d sessions, %lld samples, %lld angle rows (%s)\n", held,
              static_cast<long long>(sampleRows), static_cast<long long>(angleRows),
              complete ? "every session served, once" : "NOT what the kiosks served");
  runSql(conn, "ANALYZE");
  const double size = databaseSize();
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const double perSessionBytes = (size - emptySize) / std::max(held, 1);
  std::printf("database: %.1f MB for %d sessions (%.1f MB empty, %.1f MB after the first sync):"
              " %.2f MB per session; peak RSS of hub + kiosks %.0f MB\n",
              mb(size), held, mb(emptySize), mb(sizeAfterFirst), mb(perSessionBytes),
              usage.ru_maxrss / 1024.0);
  std::printf("%-20s %12s %10s %10s %10s %10s\n", "table", "rows", "table MB", "index MB", "total MB", "B/row");
  for (const auto& row : queryRows(conn,
           "SELECT c.relname, greatest(c.reltuples, 0)::bigint, pg_table_size(c.oid), pg_indexes_size(c.oid),"
           " pg_total_relation_size(c.oid) FROM pg_class c JOIN pg_namespace n ON n.oid = c.relnamespace"
           " WHERE n.nspname = 'public' AND c.relkind = 'r' ORDER BY pg_total_relation_size(c.oid) DESC")) {
    const double rows = std::stod(*row[1]), total = std::stod(*row[4]);
    std::printf("%-20s %12.0f %10.1f %10.1f %10.1f %10s\n", row[0]->c_str(), rows, mb(std::stod(*row[2])),
                mb(std::stod(*row[3])), mb(total), rows >= 1000 ? std::to_string(std::lround(total / rows)).c_str() : "-");
  }
  if (days < 365 && first.sessions > 0) {
    const double yearSessions = static_cast<double>(kiosks) * 365;
    std::printf("a year (%d x 365 sessions) at the rates per session measured here: first sync"
                " %.2f h, %.1f GB over HTTP, database %.1f GB\n",
                kiosks, yearSessions * first.wall_s / first.sessions / 3600,
                yearSessions * static_cast<double>(first.traffic.bytesOut) / first.sessions / 1e9,
                yearSessions * perSessionBytes / 1e9);
  }
  fleet.clear();
  std::filesystem::remove_all(tokens);
  if (!std::getenv("KEEP")) runSql(server.connection, "DROP DATABASE hub_bench_sync WITH (FORCE)");
  return complete && first.failures + nightly.failures + idle.failures == 0 ? 0 : 1;
}
