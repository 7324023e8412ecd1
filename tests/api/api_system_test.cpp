// The REST API of the real armcapd over loopback HTTP(S): every endpoint, auth, TLS, errors.
#include "api_daemon.h"
#include "held_port.h"
#include "raw_client.h"

#include <armcap/daemon/storage.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/stat.h>

#include <cstdlib>
#include <iostream>
#include <regex>

using armcap::daemon::Storage;
using armcap::test::ApiDaemon;
using armcap::test::bodyOf;
using armcap::test::connectLoopback;
using armcap::test::readResponse;
using armcap::test::sendAll;
using armcap::test::sleepFor;
using armcap::test::statusOf;
using json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

json body(const httplib::Result& res) { return json::parse(res->body); }

// Polls GET /api/v1/sessions/{id} until its state is `state` (or timeout_s passes).
bool waitForState(httplib::Client& cli, int64_t id, const std::string& state, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    const auto res = cli.Get("/api/v1/sessions/" + std::to_string(id));
    if (res && res->status == 200 && body(res)["session"]["state"] == state) return true;
    sleepFor(0.25);
  }
  return false;
}

// Whether the LED reads `lit` at least once within 3 s (patterns blink; levels are sampled).
bool ledSeen(httplib::Client& cli, const std::string& led, bool lit) {
  for (int i = 0; i < 60; ++i) {
    const auto res = cli.Get("/api/v1/status");
    if (res && res->status == 200 && body(res)["leds"][led] == lit) return true;
    sleepFor(0.05);
  }
  return false;
}

// Expects an error status with the JSON body of daemon/daemon.md.
void expectError(const httplib::Result& res, int status, const std::string& where) {
  ASSERT_TRUE(res) << where << ": no answer";
  EXPECT_EQ(res->status, status) << where << ": " << res->body;
  EXPECT_EQ(res->get_header_value("Content-Type"), "application/json") << where;
  const json error = json::parse(res->body, nullptr, false);
  ASSERT_TRUE(error.is_object()) << where << ": " << res->body;
  EXPECT_TRUE(error.contains("error") && error.contains("detail")) << where << ": " << res->body;
}

class ApiSystem : public ::testing::Test {
 protected:
  void SetUp() override {
    daemon_ = std::make_unique<ApiDaemon>(
        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    configure(*daemon_);
    ASSERT_TRUE(daemon_->start()) << daemon_->log();
    cli_ = daemon_->client();
    // The API is up before READY; the tests start from an idle box with its camera streaming.
    ASSERT_TRUE(daemon_->waitUntilIdle()) << "armcapd did not become idle:\n" << daemon_->log();
  }
  void TearDown() override {
    if (daemon_->running()) {
      EXPECT_EQ(daemon_->terminate(), 0) << daemon_->log();
    }
  }

  // Settings of a derived fixture's daemon, before it starts.
  virtual void configure(ApiDaemon&) {}

  // Records for about seconds through the API and waits until the session is processed.
  int64_t recordProcessedSession(double seconds) {
    const auto started = cli_->Post("/api/v1/sessions/start", "", "application/json");
    EXPECT_TRUE(started && started->status == 201) << (started ? started->body : "no answer");
    const int64_t id = body(started)["session_id"];
    sleepFor(seconds);
    const auto stopped = cli_->Post("/api/v1/sessions/stop", "", "application/json");
    EXPECT_TRUE(stopped && stopped->status == 200);
    EXPECT_TRUE(waitForState(*cli_, id, "done", 120)) << daemon_->log();
    return id;
  }

  std::unique_ptr<ApiDaemon> daemon_;
  std::unique_ptr<httplib::Client> cli_;
};

TEST_F(ApiSystem, HealthzNeedsNoTokenEverythingElseDoes) {
  // The token file: 64 hex digits from getrandom, readable by the daemon's user only.
  struct stat info {};
  ASSERT_EQ(::stat((daemon_->stateDir() / "api.token").c_str(), &info), 0);
  EXPECT_EQ(info.st_mode & 0777, 0600);
  EXPECT_TRUE(std::regex_match(daemon_->token(), std::regex("[0-9a-f]{64}")));

  const auto anonymous = daemon_->client("");
  const auto health = anonymous->Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);

  for (const char* path : {"/api/v1/status", "/api/v1/sessions", "/api/v1/sessions/1",
                           "/api/v1/sessions/1/angles.csv", "/metrics"}) {
    expectError(anonymous->Get(path), 401, std::string("no token ") + path);
    const auto wrong = daemon_->client(std::string(64, '0'));
    expectError(wrong->Get(path), 401, std::string("wrong token ") + path);
    const auto prefix = daemon_->client(daemon_->token().substr(0, 63));
    expectError(prefix->Get(path), 401, std::string("63-digit prefix ") + path);
  }
  expectError(anonymous->Post("/api/v1/sessions/start", "", "application/json"), 401, "start");
  expectError(anonymous->Delete("/api/v1/sessions/1"), 401, "delete");
  EXPECT_EQ(anonymous->Get("/api/v1/status")->get_header_value("WWW-Authenticate"),
            "Bearer realm=\"armcapd\"");
  // Nothing was started by the refused requests.
  EXPECT_EQ(body(cli_->Get("/api/v1/status"))["state"], "idle");
}

TEST_F(ApiSystem, StatusReportsStateLedsVersionAndCamera) {
  // The status's LEDs are read at each status refresh (twice a second), so right after the
  // box turns idle they may still show the lamp test (all lit): wait for the idle pattern.
  bool idleLeds = false;
  for (int i = 0; i < 60 && !idleLeds; ++i, sleepFor(0.05)) {
    const auto res = cli_->Get("/api/v1/status");
    if (!res || res->status != 200) continue;
    const json leds = body(res)["leds"];
    idleLeds = leds["ready"] == true && leds["recording"] == false && leds["processing"] == false &&
               leds["fault"] == false;
  }
  EXPECT_TRUE(idleLeds);
  const auto res = cli_->Get("/api/v1/status");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200);
  const json s = body(res);
  EXPECT_EQ(s["state"], "idle");
  EXPECT_EQ(s["version"], "0.1.0");
  EXPECT_GE(s["uptime_s"].get<double>(), 0.0);
  EXPECT_LT(s["uptime_s"].get<double>(), 60.0);
  EXPECT_EQ(s["queue"], 0);
  EXPECT_TRUE(s["camera"]["ok"].get<bool>());
  EXPECT_TRUE(s["storage"]["ok"].get<bool>());
  EXPECT_FALSE(s["leds"]["recording"].get<bool>());
  EXPECT_FALSE(s["leds"]["fault"].get<bool>());
  EXPECT_TRUE(s["session"].is_null());
  EXPECT_EQ(s["samples_dropped"], 0);
}

TEST_F(ApiSystem, SessionLifecycleExportsAndDelete) {
  // Start: 201 with the id; a second start is refused with the reason.
  const auto started = cli_->Post("/api/v1/sessions/start", "", "application/json");
  ASSERT_TRUE(started);
  ASSERT_EQ(started->status, 201) << started->body;
  const int64_t id = body(started)["session_id"];
  EXPECT_GT(id, 0);
  expectError(cli_->Post("/api/v1/sessions/start", "", "application/json"), 409, "second start");
  const json recording = body(cli_->Get("/api/v1/status"));
  EXPECT_EQ(recording["state"], "recording");
  EXPECT_EQ(recording["session"]["id"], id);
  EXPECT_TRUE(ledSeen(*cli_, "recording", true));
  expectError(cli_->Delete("/api/v1/sessions/" + std::to_string(id)), 409, "delete recording");
  expectError(
      cli_->Post("/api/v1/sessions/" + std::to_string(id) + "/process", "", "application/json"),
      409, "process recording");
  expectError(cli_->Get("/api/v1/sessions/" + std::to_string(id) + "/angles.csv"), 404,
              "file before processing");
  const json listed = body(cli_->Get("/api/v1/sessions"));
  ASSERT_EQ(listed["sessions"].size(), 1u);
  EXPECT_EQ(listed["sessions"][0]["state"], "recording");

  sleepFor(6);
  const auto stopped = cli_->Post("/api/v1/sessions/stop", "", "application/json");
  ASSERT_TRUE(stopped);
  EXPECT_EQ(stopped->status, 200) << stopped->body;
  EXPECT_EQ(body(stopped)["session_id"], id);
  expectError(cli_->Post("/api/v1/sessions/stop", "", "application/json"), 409, "second stop");
  ASSERT_TRUE(waitForState(*cli_, id, "done", 120)) << daemon_->log();

  // Detail: metadata, report, per-joint summary and the plotted series.
  const json detail = body(cli_->Get("/api/v1/sessions/" + std::to_string(id)));
  EXPECT_EQ(detail["session"]["end_reason"], "api");
  EXPECT_NEAR(detail["session"]["duration_s"].get<double>(), 6.0, 1.5);
  EXPECT_EQ(detail["report"]["armcap_version"], "0.1.0");
  ASSERT_EQ(detail["joints"].size(), 4u);
  for (const json& joint : detail["joints"]) {
    // The simulated protocol moves every joint (algo/kinematics.md limits bound the numbers).
    EXPECT_GT(joint["range_deg"].get<double>(), 0.5) << joint;
    EXPECT_LT(joint["range_deg"].get<double>(), 200.0) << joint;
    EXPECT_GT(joint["peak_velocity_deg_s"].get<double>(), 0.5) << joint;
    EXPECT_LT(joint["peak_velocity_deg_s"].get<double>(), 1000.0) << joint;
  }
  const size_t samples = detail["series"]["time_s"].size();
  EXPECT_GT(samples, 100u);  // 6 s at the 30 Hz grid
  EXPECT_EQ(detail["series"]["angles_deg"]["elbow_flexion"].size(), samples);
  EXPECT_EQ(detail["series"]["hand_m"]["x"].size(), samples);
  EXPECT_EQ(detail["files"].size(), 5u);  // metrics.json too

  // The list: state done, a quality summary.
  const json list = body(cli_->Get("/api/v1/sessions?limit=10"));
  ASSERT_EQ(list["sessions"].size(), 1u);
  EXPECT_EQ(list["sessions"][0]["state"], "done");
  // The fraction is the report's own (estimated / all IK samples). Above 0.9 when the camera
  // kept near 30 Hz; a machine too loaded to render that (ASan on 2 busy cores: 8-15 Hz)
  // leaves gaps on the 30 Hz grid that are rightly not estimated, so that part is conditional.
  const json quality = list["sessions"][0]["quality"];
  const double fraction = quality["estimated_fraction"].get<double>();
  EXPECT_DOUBLE_EQ(fraction, detail["report"]["ik"]["estimated_samples"].get<double>() /
                                 detail["report"]["ik"]["samples"].get<double>());
  EXPECT_GT(fraction, 0.0);
  EXPECT_LE(fraction, 1.0);
  if (quality["measured_rate_Hz"].get<double>() >= 25) {
    EXPECT_GT(fraction, 0.9) << quality;
  }

  // The files of daemon/armcap/cli.md with their media types and attachment names.
  const std::string base = "/api/v1/sessions/" + std::to_string(id) + "/";
  const struct {
    const char* name;
    const char* type;
    const char* begins;
  } files[] = {
      {"angles.csv", "text/csv; charset=utf-8",
       "time_s,shoulder_flexion_deg,shoulder_abduction_deg,shoulder_rotation_deg,elbow_flexion_"
       "deg\n"},
      {"angles.mot", "text/plain; charset=utf-8", ""},
      {"markers.trc", "text/plain; charset=utf-8", "PathFileType\t4"},
      {"report.json", "application/json", "{"},
      {"metrics.json", "application/json", "{"},
  };
  for (const auto& f : files) {
    const auto res = cli_->Get(base + f.name);
    ASSERT_TRUE(res);
    ASSERT_EQ(res->status, 200) << f.name;
    EXPECT_EQ(res->get_header_value("Content-Type"), f.type) << f.name;
    EXPECT_EQ(res->get_header_value("Content-Disposition"),
              "attachment; filename=\"session-" + std::to_string(id) + "-" + f.name + "\"");
    EXPECT_EQ(res->body.rfind(f.begins, 0), 0u) << f.name << ": " << res->body.substr(0, 80);
  }
  const auto csv = cli_->Get(base + "angles.csv");
  EXPECT_EQ(static_cast<size_t>(std::count(csv->body.begin(), csv->body.end(), '\n')), samples + 1);
  EXPECT_TRUE(json::parse(cli_->Get(base + "report.json")->body).contains("range_of_motion"));
  // The job's movement metrics, stored and served: the same movements as its metrics.json.
  const json metrics = body(cli_->Get(base + "metrics"));
  const json metricsFile = json::parse(cli_->Get(base + "metrics.json")->body);
  EXPECT_EQ(metrics["movements"].size(), metricsFile["movements"].size());
  EXPECT_EQ(metrics["summary"]["status"], metricsFile["summary"]["status"]);
  EXPECT_EQ(body(cli_->Get("/api/v1/progress"))["adherence"]["days_with_session_last_30"], 1);
  EXPECT_NE(cli_->Get(base + "angles.mot")->body.find("elbow_flex"), std::string::npos);

  // Process again now: 202, queued, done again.
  const auto queued = cli_->Post(base + "process", "", "application/json");
  ASSERT_TRUE(queued);
  EXPECT_EQ(queued->status, 202) << queued->body;
  EXPECT_TRUE(waitForState(*cli_, id, "done", 120));

  // Delete: 204, then the session and its files are gone.
  const auto deleted = cli_->Delete("/api/v1/sessions/" + std::to_string(id));
  ASSERT_TRUE(deleted);
  EXPECT_EQ(deleted->status, 204) << deleted->body;
  expectError(cli_->Get("/api/v1/sessions/" + std::to_string(id)), 404, "deleted session");
  expectError(cli_->Get(base + "angles.csv"), 404, "deleted file");
  expectError(cli_->Delete("/api/v1/sessions/" + std::to_string(id)), 404, "second delete");
  EXPECT_EQ(body(cli_->Get("/api/v1/sessions"))["sessions"].size(), 0u);

  // The deleted id is never handed out again, and the new session's uid is its own.
  const auto next = cli_->Post("/api/v1/sessions/start", "", "application/json");
  ASSERT_TRUE(next && next->status == 201);
  const int64_t nextId = body(next)["session_id"];
  EXPECT_EQ(nextId, id + 1);
  const json listedNext = body(cli_->Get("/api/v1/sessions"));
  ASSERT_EQ(listedNext["sessions"].size(), 1u);
  EXPECT_TRUE(std::regex_match(listedNext["sessions"][0]["uid"].get<std::string>(),
                               std::regex("[0-9a-f]{8}-[0-9a-f]{4}-4[0-9a-f]{3}-[89ab][0-9a-f]{3}-"
                                          "[0-9a-f]{12}")));
  EXPECT_NE(listedNext["sessions"][0]["uid"], detail["session"]["uid"]);
  EXPECT_EQ(cli_->Post("/api/v1/sessions/stop", "", "application/json")->status, 200);
}

class ApiSystemKeepRecording : public ApiSystem {
 protected:
  void configure(ApiDaemon& daemon) override { daemon.keepRecording = true; }
};

// DELETE once removed only the database row, leaving the session's kept images (hundreds of
// MB, and the patient's pictures) in STATE_DIR/recordings. Now the folder goes first, then
// the row; a folder that is a link out of the recordings directory is refused (409) and
// neither it, what it points at, nor the session is touched, so a retry works once it is
// dealt with.
TEST_F(ApiSystemKeepRecording, DeleteRemovesTheKeptImagesAndOnlyInsideTheRecordingsDirectory) {
  const int64_t first = recordProcessedSession(2.5);
  sleepFor(1.2);  // a new session needs a second later start to sort apart
  const int64_t second = recordProcessedSession(2.5);
  const fs::path recordings = daemon_->stateDir() / "recordings";
  const fs::path firstFolder = recordings / ("session-" + std::to_string(first));
  const fs::path secondFolder = recordings / ("session-" + std::to_string(second));
  size_t firstFiles = 0;
  for (const auto& entry : fs::recursive_directory_iterator(firstFolder)) {
    (void)entry;
    ++firstFiles;
  }
  ASSERT_TRUE(fs::exists(firstFolder / "camera.json")) << daemon_->log();
  ASSERT_GT(firstFiles, 10u);  // camera.json, the indexes and a pair of images per frame

  // The second session's folder moved out and replaced by a link to it: refused, untouched.
  const fs::path moved = daemon_->dir() / "moved-out";
  fs::rename(secondFolder, moved);
  fs::create_directory_symlink(moved, secondFolder);
  const auto refused = cli_->Delete("/api/v1/sessions/" + std::to_string(second));
  expectError(refused, 409, "delete through a link");
  EXPECT_NE(refused->body.find("symbolic link"), std::string::npos) << refused->body;
  EXPECT_TRUE(fs::exists(moved / "camera.json"));
  EXPECT_TRUE(fs::is_symlink(secondFolder));
  EXPECT_EQ(cli_->Get("/api/v1/sessions/" + std::to_string(second))->status, 200);

  // The first: 204, its folder and its row gone, the log says what was removed.
  const auto deleted = cli_->Delete("/api/v1/sessions/" + std::to_string(first));
  ASSERT_TRUE(deleted);
  EXPECT_EQ(deleted->status, 204) << deleted->body;
  EXPECT_FALSE(fs::exists(fs::symlink_status(firstFolder)));
  EXPECT_TRUE(fs::exists(recordings));
  {
    Storage storage((daemon_->stateDir() / "armcap.db").string());
    EXPECT_FALSE(storage.session(first).has_value());
    EXPECT_TRUE(storage.session(second).has_value());
  }
  expectError(cli_->Get("/api/v1/sessions/" + std::to_string(first)), 404, "deleted session");
  EXPECT_NE(
      daemon_->log().find("api: session " + std::to_string(first) + ": recording " +
                          fs::canonical(recordings).string() + "/session-" + std::to_string(first) +
                          " removed (" + std::to_string(firstFiles + 1) + " files and folders)"),
      std::string::npos)
      << daemon_->log();

  // The link removed by hand: the retry deletes the session (nothing left to remove).
  fs::remove(secondFolder);
  const auto retried = cli_->Delete("/api/v1/sessions/" + std::to_string(second));
  ASSERT_TRUE(retried);
  EXPECT_EQ(retried->status, 204) << retried->body;
  EXPECT_TRUE(fs::exists(moved / "camera.json"));  // never armcapd's to remove once moved out
  EXPECT_EQ(body(cli_->Get("/api/v1/sessions"))["sessions"].size(), 0u);
}

TEST_F(ApiSystem, ListFiltersNewestFirstAndButtonSessionsAppear) {
  // One session by the button, one by the API: both listed, newest first.
  daemon_->press();
  sleepFor(2.5);
  daemon_->press();
  sleepFor(1.2);  // a new session needs a second later start to sort apart
  const int64_t second = recordProcessedSession(2.5);
  const json all = body(cli_->Get("/api/v1/sessions"));
  ASSERT_EQ(all["sessions"].size(), 2u) << all;
  EXPECT_EQ(all["sessions"][0]["id"], second);
  EXPECT_EQ(all["sessions"][1]["end_reason"], "button");
  EXPECT_EQ(body(cli_->Get("/api/v1/sessions?limit=1"))["sessions"].size(), 1u);
  EXPECT_EQ(body(cli_->Get("/api/v1/sessions?since=2000-01-01T00:00:00Z"))["sessions"].size(), 2u);
  EXPECT_EQ(body(cli_->Get("/api/v1/sessions?since=2999-01-01"))["sessions"].size(), 0u);
  const std::string started = all["sessions"][0]["started_at"];
  EXPECT_EQ(body(cli_->Get("/api/v1/sessions?since=" + started))["sessions"].size(), 1u) << started;
}

// What a puller (the clinic hub) needs: the change feed from its cursor, in change order, and
// each session's samples as stored. Both sessions start by POSTs that carry neither
// Content-Length nor Transfer-Encoding, as `curl -X POST URL` sends them: an empty body
// (RFC 9112 6.3), not a 400 or 411.
TEST_F(ApiSystem, ChangeFeedAndSamplesForAPullerAndBodylessPosts) {
  auto bodylessPost = [&](const std::string& path) {
    const int fd = connectLoopback(daemon_->port());
    EXPECT_GE(fd, 0);
    sendAll(fd, "POST " + path + " HTTP/1.1\r\nHost: box\r\nAuthorization: Bearer " +
                    daemon_->token() + "\r\n\r\n");
    std::string buffered;
    const std::string response = readResponse(fd, buffered);
    ::close(fd);
    return response;
  };
  const std::string started = bodylessPost("/api/v1/sessions/start");
  ASSERT_EQ(statusOf(started), 201) << started;
  const int64_t first = json::parse(bodyOf(started))["session_id"];
  sleepFor(3);
  const std::string stopped = bodylessPost("/api/v1/sessions/stop");
  ASSERT_EQ(statusOf(stopped), 200) << stopped;
  ASSERT_TRUE(waitForState(*cli_, first, "done", 120)) << daemon_->log();
  sleepFor(1.2);  // the simulated subject back at rest
  const int64_t second = recordProcessedSession(2.5);

  const json all = body(cli_->Get("/api/v1/sessions?changed_after=0"));
  ASSERT_EQ(all["sessions"].size(), 2u) << all;
  EXPECT_EQ(all["sessions"][0]["id"], first);  // change order: the first finished first
  EXPECT_EQ(all["sessions"][1]["id"], second);
  const int64_t firstChange = all["sessions"][0]["change"];
  const int64_t lastChange = all["sessions"][1]["change"];
  EXPECT_GT(lastChange, firstChange);
  // From the first's number: the second only; from the last: nothing; the limit pages.
  const json after = body(cli_->Get("/api/v1/sessions?changed_after=" + std::to_string(firstChange)));
  ASSERT_EQ(after["sessions"].size(), 1u);
  EXPECT_EQ(after["sessions"][0]["id"], second);
  EXPECT_EQ(body(cli_->Get("/api/v1/sessions?changed_after=" + std::to_string(lastChange)))
                ["sessions"].size(), 0u);
  EXPECT_EQ(body(cli_->Get("/api/v1/sessions?changed_after=0&limit=1"))["sessions"][0]["id"], first);
  // Reprocessing is a change: the first comes back, above the last number.
  ASSERT_EQ(cli_->Post("/api/v1/sessions/" + std::to_string(first) + "/process", "",
                       "application/json")->status, 202);
  json changed;
  for (int i = 0; i < 480; ++i, sleepFor(0.25)) {
    changed = body(cli_->Get("/api/v1/sessions?changed_after=" + std::to_string(lastChange)));
    if (changed["sessions"].size() == 1 && changed["sessions"][0]["state"] == "done") break;
  }
  ASSERT_EQ(changed["sessions"].size(), 1u) << changed;
  EXPECT_EQ(changed["sessions"][0]["state"], "done");
  EXPECT_EQ(changed["sessions"][0]["id"], first);
  EXPECT_GT(changed["sessions"][0]["change"].get<int64_t>(), lastChange);

  // The samples: one row per stored sample, the stored numbers under their columns.
  const json samples = body(cli_->Get("/api/v1/sessions/" + std::to_string(second) + "/samples"));
  ASSERT_EQ(samples["columns"].size(), 25u);
  EXPECT_EQ(samples["columns"][3], "shoulder_u_px");
  EXPECT_EQ(samples["columns"][24], "truth_elbow_flexion_deg");
  Storage storage((daemon_->stateDir() / "armcap.db").string());
  const auto stored = storage.samples(second);
  ASSERT_EQ(samples["rows"].size(), stored.size());
  ASSERT_GT(stored.size(), 20u);
  EXPECT_EQ(samples["session"]["samples"], stored.size());
  for (size_t i = 0; i < stored.size(); i += 7) {
    const json& row = samples["rows"][i];
    EXPECT_EQ(row[0].get<int64_t>(), stored[i].frameNumber);
    EXPECT_EQ(row[1].get<double>(), stored[i].deviceTime_s);  // exact: JSON round trip
    for (int m = 0; m < 3; ++m) {
      const auto& marker = stored[i].markers[m];
      EXPECT_EQ(row[7 + 6 * m].is_null(), std::isnan(marker.position_m.z)) << i;
      if (!row[7 + 6 * m].is_null()) {
        EXPECT_EQ(row[7 + 6 * m].get<double>(), marker.position_m.z);
      }
      EXPECT_EQ(row[8 + 6 * m].get<int>(), marker.state);
    }
    ASSERT_TRUE(stored[i].truthDeg);  // the simulated camera knows the truth
    EXPECT_EQ(row[24].get<double>(), (*stored[i].truthDeg)[3]);
  }

  EXPECT_TRUE(samples["next_after_frame"].is_null());  // the default page holds them all
  // In pages: each from the frame after the previous page's last, together the same rows.
  json paged = json::array();
  std::string afterFrame;
  for (int page = 0; page < 100; ++page) {
    const json p = body(cli_->Get("/api/v1/sessions/" + std::to_string(second) + "/samples?limit=7" +
                                  (afterFrame.empty() ? "" : "&after_frame=" + afterFrame)));
    ASSERT_LE(p["rows"].size(), 7u);
    for (const json& row : p["rows"]) paged.push_back(row);
    if (p["next_after_frame"].is_null()) break;
    EXPECT_EQ(p["rows"].size(), 7u);
    EXPECT_EQ(p["next_after_frame"], p["rows"].back()[0]);
    afterFrame = std::to_string(p["next_after_frame"].get<int64_t>());
  }
  EXPECT_EQ(paged, samples["rows"]);
  const std::string base = "/api/v1/sessions/" + std::to_string(second) + "/samples";
  expectError(cli_->Get(base + "?limit=0"), 400, "limit 0");
  expectError(cli_->Get(base + "?limit=50001"), 400, "limit above the page maximum");
  expectError(cli_->Get(base + "?after_frame=-1"), 400, "negative frame");
  expectError(cli_->Get(base + "?page=2"), 400, "unknown parameter");

  expectError(cli_->Get("/api/v1/sessions?changed_after=-1"), 400, "negative cursor");
  expectError(cli_->Get("/api/v1/sessions?changed_after=x"), 400, "cursor x");
  expectError(cli_->Get("/api/v1/sessions?changed_after=1&since=2026-01-01"), 400, "both");
  expectError(cli_->Get("/api/v1/sessions/999/samples"), 404, "samples of no session");
}

TEST_F(ApiSystem, BadRequestsAreFourHundredsWithJsonBodies) {
  expectError(cli_->Get("/api/v1/sessions?since=yesterday"), 400, "bad since");
  expectError(cli_->Get("/api/v1/sessions?since=2026-13-01T00:00:00Z"), 400, "month 13");
  expectError(cli_->Get("/api/v1/sessions?since=2026-12-01T00:00:00"), 400, "no zone");
  expectError(cli_->Get("/api/v1/sessions?since=2025-02-29"), 400, "no such day");
  expectError(cli_->Get("/api/v1/sessions?limit=0"), 400, "limit 0");
  expectError(cli_->Get("/api/v1/sessions?limit=abc"), 400, "limit abc");
  expectError(cli_->Get("/api/v1/sessions?limit=100000"), 400, "limit too big");
  expectError(cli_->Get("/api/v1/sessions?colour=red"), 400, "unknown parameter");
  expectError(cli_->Post("/api/v1/sessions/start", "{not json", "application/json"), 400,
              "bad JSON");
  expectError(cli_->Post("/api/v1/sessions/start", "[1,2]", "application/json"), 400, "JSON array");
  expectError(cli_->Post("/api/v1/sessions/start", "{\"subjct\":1}", "application/json"), 400,
              "unknown field");
  expectError(
      cli_->Post("/api/v1/sessions/start", std::string(100 * 1024, 'x'), "application/json"), 413,
      "oversized body");
  EXPECT_EQ(body(cli_->Get("/api/v1/status"))["state"], "idle");  // none of them started one

  expectError(cli_->Get("/api/v1/sessions/999"), 404, "unknown id");
  expectError(cli_->Get("/api/v1/sessions/999/angles.csv"), 404, "unknown id file");
  expectError(cli_->Post("/api/v1/sessions/999/process", "", "application/json"), 404,
              "unknown id process");
  expectError(cli_->Delete("/api/v1/sessions/999"), 404, "unknown id delete");
  expectError(cli_->Get("/api/v1/sessions/0"), 404, "id 0");
  expectError(cli_->Get("/api/v1/sessions/abc"), 404, "id abc");
  expectError(cli_->Get("/api/v1/sessions/99999999999999999999999"), 404, "huge id");
  expectError(cli_->Get("/api/v1/sessions/1/secrets.txt"), 404, "unknown file");
  expectError(cli_->Get("/api/v2/status"), 404, "unknown route");
  // Invalid UTF-8 echoed into "detail" once made json::dump throw and end armcapd (fuzz_api).
  expectError(cli_->Get("/api/v1/%ff%fe"), 404, "invalid UTF-8 path");
  expectError(cli_->Get("/api/v1/sessions?since=%ff%c3"), 400, "invalid UTF-8 parameter");
  expectError(cli_->Get("/api/v1/sessions?%ff=1"), 400, "invalid UTF-8 parameter name");

  const auto put = cli_->Put("/api/v1/status", "", "application/json");
  expectError(put, 405, "PUT status");
  EXPECT_EQ(put->get_header_value("Allow"), "GET");
  expectError(cli_->Get("/api/v1/sessions/start"), 405, "GET start");
  expectError(cli_->Delete("/api/v1/sessions"), 405, "DELETE list");
  expectError(cli_->Post("/api/v1/sessions/1/angles.csv", "", "text/plain"), 405, "POST file");

  // Still serving after all that.
  EXPECT_EQ(cli_->Get("/healthz")->status, 200);
  EXPECT_TRUE(daemon_->running());
}

TEST_F(ApiSystem, MetricsArePrometheusText) {
  const int64_t id = recordProcessedSession(2.5);
  const int64_t sessionSamples =
      body(cli_->Get("/api/v1/sessions/" + std::to_string(id)))["session"]["samples"];
  cli_->Get("/api/v1/sessions/424242");  // one 404 to count
  const auto res = cli_->Get("/metrics");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200);
  EXPECT_EQ(res->get_header_value("Content-Type"), "text/plain; version=0.0.4; charset=utf-8");
  const std::string& text = res->body;
  std::smatch m;
  ASSERT_TRUE(
      std::regex_search(text, m, std::regex("\narmcap_frames_captured_total ([0-9.e+]+)\n")));
  // Every frame of the 2.5 s session was captured, and more while idle (however many the
  // machine rendered: this counts, it does not time).
  EXPECT_GT(sessionSamples, 0);
  EXPECT_GT(std::stod(m[1]), static_cast<double>(sessionSamples));
  EXPECT_NE(text.find("\narmcap_samples_dropped_total 0\n"), std::string::npos);
  // The simulator sends no bad frame unless told to (tests/faults inject them).
  EXPECT_NE(text.find("\narmcap_frames_wrong_size_total 0\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\narmcap_frames_garbage_depth_total 0\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\narmcap_job_duration_seconds_count 1\n"), std::string::npos);
  ASSERT_TRUE(std::regex_search(
      text, m, std::regex("armcap_marker_present_fraction\\{marker=\"hand\"\\} ([0-9.e+-]+)")));
  EXPECT_GT(std::stod(m[1]), 0.3);
  EXPECT_LE(std::stod(m[1]), 1.0);
  EXPECT_NE(text.find("armcap_http_requests_total{code=\"404\"} 1\n"), std::string::npos) << text;
  EXPECT_TRUE(
      std::regex_search(text, std::regex("armcap_http_requests_total\\{code=\"200\"\\} [1-9]")));
  // Every sample line is "name{labels} value" after its HELP and TYPE.
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);)
    EXPECT_TRUE(std::regex_match(
        line,
        std::regex("# (HELP|TYPE) armcap_\\w+ .+|armcap_\\w+(\\{\\w+=\"[^\"]*\"\\})? [-0-9.e+]+")))
        << line;
}

TEST_F(ApiSystem, DashboardIsServedWithoutTokenAndApiPortGoesAway) {
  const auto anonymous = daemon_->client("");
  const auto page = anonymous->Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_EQ(page->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_NE(page->body.find("<script src=\"/app.js\">"), std::string::npos);
  EXPECT_EQ(page->body.find("http://"), std::string::npos);  // no CDN: the kiosk may be offline
  EXPECT_EQ(page->body.find("https://"), std::string::npos);
  const auto js = anonymous->Get("/app.js");
  ASSERT_TRUE(js);
  EXPECT_EQ(js->get_header_value("Content-Type"), "text/javascript; charset=utf-8");
  EXPECT_NE(js->body.find("Authorization"), std::string::npos);
  EXPECT_EQ(anonymous->Get("/style.css")->status, 200);

  EXPECT_EQ(daemon_->terminate(), 0) << daemon_->log();
  EXPECT_FALSE(std::filesystem::exists(daemon_->stateDir() / "api.port"));
  EXPECT_NE(daemon_->log().find("api: listening on http://127.0.0.1:"), std::string::npos);
}

size_t occurrences(const std::string& text, const std::string& part) {
  size_t count = 0;
  for (size_t at = text.find(part); at != std::string::npos; at = text.find(part, at + 1)) ++count;
  return count;
}

// Polls the log until it holds part (or timeout_s passes, or armcapd ended).
bool waitForLog(const ApiDaemon& daemon, const std::string& part, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline && daemon.running()) {
    if (daemon.log().find(part) != std::string::npos) return true;
    sleepFor(0.1);
  }
  return daemon.log().find(part) != std::string::npos;
}

// SIGHUP re-reads the token file: deleting it revokes the token (a new one is made), a file
// opened to other users refuses everything until it is closed again.
TEST_F(ApiSystem, SighupRereadsTheTokenAndADeletedFileRevokesIt) {
  const std::string old = daemon_->token();
  const fs::path file = daemon_->stateDir() / "api.token";
  auto statusWith = [&](const std::string& token) {
    const auto res = daemon_->client(token)->Get("/api/v1/status");
    return res ? res->status : -1;
  };
  auto hangUp = [&](const std::string& logged) {
    const size_t before = occurrences(daemon_->log(), logged);
    ::kill(daemon_->pid(), SIGHUP);
    for (int i = 0; i < 100 && occurrences(daemon_->log(), logged) == before; ++i) sleepFor(0.05);
    return occurrences(daemon_->log(), logged) > before;
  };
  fs::remove(file);
  ASSERT_TRUE(hangUp("api: token reloaded")) << daemon_->log();
  const std::string fresh = armcap::test::readText(file).substr(0, 64);
  EXPECT_NE(fresh, old);
  EXPECT_EQ(fs::status(file).permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write);
  EXPECT_EQ(statusWith(old), 401);
  EXPECT_EQ(statusWith(fresh), 200);

  fs::permissions(file, fs::perms::others_read, fs::perm_options::add);
  ASSERT_TRUE(hangUp("open to other users")) << daemon_->log();
  EXPECT_EQ(statusWith(fresh), 401);
  fs::permissions(file, fs::perms::others_read, fs::perm_options::remove);
  ASSERT_TRUE(hangUp("api: token reloaded")) << daemon_->log();
  EXPECT_EQ(statusWith(fresh), 200);
}

// A port another armcapd holds for good: said once with bind()'s reason, the box runs on
// (it keeps trying every 10 s: ApiStartup.HeldPortIsRetriedAndTheApiAnswersOnceFreed).
TEST(ApiStartup, TakenPortIsLoggedAndTheApplianceRunsOn) {
  ApiDaemon first("taken-first");
  ASSERT_TRUE(first.start());
  ApiDaemon second("taken-second");
  second.listen = "127.0.0.1:" + std::to_string(first.port());
  EXPECT_FALSE(second.start(8));  // never writes api.port
  EXPECT_TRUE(second.running()) << second.log();
  EXPECT_EQ(occurrences(second.log(), "api: [api] listen " + second.listen +
                                          ": cannot bind: Address already in use; running "
                                          "without the REST API, trying again every 10 s\n"),
            1u)
      << second.log();
  EXPECT_EQ(second.terminate(), 0);
  EXPECT_EQ(first.terminate(), 0);
}

// A box that booted before its network (or with its port held for a while) stayed without an
// API until restarted: the start is now retried every 10 s, the reason logged once, and the
// button, capture and jobs work meanwhile.
TEST(ApiStartup, HeldPortIsRetriedAndTheApiAnswersOnceFreed) {
  armcap::test::HeldPort held;
  ApiDaemon daemon("retry");
  daemon.listen = "127.0.0.1:" + std::to_string(held.port());
  ASSERT_TRUE(daemon.launch());
  const std::string failure = "cannot bind: Address already in use; running without the REST API";
  ASSERT_TRUE(waitForLog(daemon, failure, 30)) << daemon.log();
  const auto firstFailure = std::chrono::steady_clock::now();

  // The button records and the job processes while there is no API.
  ASSERT_TRUE(waitForLog(daemon, "state fault -> idle", 30)) << daemon.log();
  daemon.press();
  ASSERT_TRUE(waitForLog(daemon, "session 1 started (button press)", 10)) << daemon.log();
  sleepFor(3);
  daemon.press();

  // Two more attempts at least (25 s > 2 x 10 s): still one line for the one reason.
  const double heldFor_s = 25;
  sleepFor(heldFor_s -
           std::chrono::duration<double>(std::chrono::steady_clock::now() - firstFailure).count());
  EXPECT_FALSE(std::filesystem::exists(daemon.stateDir() / "api.port"));
  EXPECT_EQ(occurrences(daemon.log(), failure), 1u) << daemon.log();
  EXPECT_TRUE(daemon.running());

  // Freed: the API answers within the retry interval (10 s) plus a margin for a loaded box.
  held.release();
  const auto freed = std::chrono::steady_clock::now();
  ASSERT_TRUE(daemon.waitForApi(10 + 20)) << daemon.log();
  const double took_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - freed).count();
  std::cout << "API listening " << took_s << " s after the port was freed\n";
  EXPECT_EQ(daemon.port(), held.port());
  EXPECT_EQ(occurrences(daemon.log(),
                        "api: listening on http://127.0.0.1:" + std::to_string(held.port()) + " "),
            1u)
      << daemon.log();
  EXPECT_EQ(occurrences(daemon.log(), failure), 1u) << daemon.log();
  const auto cli = daemon.client();
  ASSERT_TRUE(waitForState(*cli, 1, "done", 120)) << daemon.log();
  const json sessions = body(cli->Get("/api/v1/sessions"));
  ASSERT_EQ(sessions["sessions"].size(), 1u) << sessions;
  EXPECT_EQ(sessions["sessions"][0]["end_reason"], "button");
  EXPECT_EQ(daemon.terminate(), 0) << daemon.log();
}

// A self-signed certificate for 127.0.0.1 (key type as openssl req -newkey takes it) as the
// daemon's TLS pair; false when openssl fails.
bool makeCertificate(ApiDaemon& daemon, const std::string& keyType) {
  const std::string cert = (daemon.dir() / "cert.pem").string();
  const std::string key = (daemon.dir() / "key.pem").string();
  const std::string command = "openssl req -x509 -newkey " + keyType +
                              " -nodes -days 2 -subj /CN=127.0.0.1"
                              " -addext subjectAltName=IP:127.0.0.1 -keyout " +
                              key + " -out " + cert + " >/dev/null 2>&1";
  daemon.tlsCert = cert;
  daemon.tlsKey = key;
  return std::system(command.c_str()) == 0;
}

TEST(ApiTls, HttpsWithSelfSignedCertificate) {
  if (std::system("command -v openssl >/dev/null 2>&1") != 0)
    GTEST_SKIP()
        << "openssl is missing: cannot make a certificate (deploy/bootstrap.sh installs it)";
  ApiDaemon daemon("tls");
  ASSERT_TRUE(makeCertificate(daemon, "rsa:2048"));
  ASSERT_TRUE(daemon.start()) << daemon.log();
  EXPECT_NE(daemon.log().find("api: listening on https://127.0.0.1:"), std::string::npos);

  // Verified against the self-signed certificate as CA, host name checked.
  ASSERT_TRUE(daemon.waitUntilIdle()) << daemon.log();
  const auto cli = daemon.client();
  const auto status = cli->Get("/api/v1/status");
  ASSERT_TRUE(status) << httplib::to_string(status.error());
  EXPECT_EQ(status->status, 200);
  EXPECT_EQ(body(status)["version"], "0.1.0");
  expectError(daemon.client("")->Get("/api/v1/status"), 401, "https without token");

  // Plain HTTP to the HTTPS port gets no HTTP answer.
  httplib::Client plain("http://127.0.0.1:" + std::to_string(daemon.port()));
  plain.set_read_timeout(3);
  const auto refused = plain.Get("/healthz");
  EXPECT_TRUE(!refused || refused->status != 200);
  EXPECT_EQ(daemon.terminate(), 0) << daemon.log();
}

// Whether an openssl s_client handshake with these options succeeds against the daemon.
bool handshakes(const ApiDaemon& daemon, const std::string& options) {
  const std::string command = "openssl s_client -connect 127.0.0.1:" +
                              std::to_string(daemon.port()) + " " + options +
                              " </dev/null >/dev/null 2>&1";
  return std::system(command.c_str()) == 0;
}

// TLS 1.2 offers forward-secret AEAD suites only (the probe found static RSA and CBC/SHA-1
// ones), TLS 1.3 its own; TLS 1.0 and 1.1 are refused. Checked with an RSA and an ECDSA key.
TEST(ApiTls, OnlyForwardSecretAeadSuitesOnTls12) {
  if (std::system("command -v openssl >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "openssl is missing (deploy/bootstrap.sh installs it)";
  for (const std::string keyType : {"rsa:2048", "ec -pkeyopt ec_paramgen_curve:P-256"}) {
    ApiDaemon daemon("tls-suites");
    ASSERT_TRUE(makeCertificate(daemon, keyType)) << keyType;
    ASSERT_TRUE(daemon.start()) << daemon.log();
    const std::string kx = keyType.rfind("rsa", 0) == 0 ? "ECDHE-RSA" : "ECDHE-ECDSA";
    for (const std::string& suite :
         {kx + "-AES128-GCM-SHA256", kx + "-AES256-GCM-SHA384", kx + "-CHACHA20-POLY1305"})
      EXPECT_TRUE(handshakes(daemon, "-tls1_2 -cipher " + suite)) << suite;
    for (const std::string& suite :
         {std::string("AES128-SHA"), std::string("AES256-SHA256"), std::string("AES128-GCM-SHA256"),
          std::string("AES256-GCM-SHA384"), kx + "-AES128-SHA", kx + "-AES256-SHA384",
          std::string("DHE-RSA-AES128-GCM-SHA256"), std::string("DES-CBC3-SHA")})
      EXPECT_FALSE(handshakes(daemon, "-tls1_2 -cipher " + suite)) << suite;
    EXPECT_TRUE(handshakes(daemon, "-tls1_3"));
    EXPECT_FALSE(handshakes(daemon, "-tls1_1 -cipher DEFAULT@SECLEVEL=0"));
    EXPECT_EQ(daemon.terminate(), 0) << daemon.log();
  }
}

}  // namespace
