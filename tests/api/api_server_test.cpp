// ApiServer over a fake backend on loopback: command timeouts, stop() during a wait, the
// configured token, listen errors (label unit: no daemon, no camera).
#include <armcap/daemon/api_server.h>
#include <armcap/daemon/storage.h>

#include "held_port.h"

#include <httplib.h>

#include <gtest/gtest.h>

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

using namespace armcap::daemon;
using armcap::test::HeldPort;
namespace fs = std::filesystem;

namespace {

// Answers start at once, never answers stop (a daemon loop that hangs), refuses delete.
class FakeBackend : public ApiBackend {
 public:
  StatusSnapshot status() override {
    StatusSnapshot s;
    s.state = "idle";
    s.version = "test";
    return s;
  }
  void startSession(CommandReplyFn reply) override { reply({CommandOutcome::Accepted, "", 7}); }
  // On an HTTP worker thread while the test polls stopRequested: the flag publishes the
  // write of pendingStop (the test reads pendingStop only after it saw the flag).
  void stopSession(CommandReplyFn reply) override {
    pendingStop = std::move(reply);
    stopRequested = true;
  }
  void processSession(int64_t, CommandReplyFn reply) override {
    reply({CommandOutcome::NotFound, "no session", 0});
  }
  // Session 5's images cannot be removed (a Failed delete); every other one is recording.
  void deleteSession(int64_t id, CommandReplyFn reply) override {
    if (id == 5) return reply({CommandOutcome::Failed, "session 5 kept: cannot remove it", id});
    reply({CommandOutcome::Conflict, "session " + std::to_string(id) + " is recording", id});
  }
  void startCalibration(CommandReplyFn reply) override {
    if (calibrating.exchange(true)) return reply({CommandOutcome::Conflict, "calibrating", 0});
    reply({CommandOutcome::Accepted, "", 0});
  }
  std::optional<std::string> calibration() override { return mountingFile; }
  void sessionsAcknowledged() override { ++acknowledgements; }
  std::atomic<int> acknowledgements{0};
  std::atomic<bool> calibrating{false};
  std::optional<std::string> mountingFile;
  CommandReplyFn pendingStop;  // called late by the test: must stay safe
  std::atomic<bool> stopRequested{false};
};

class ApiServerFake : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("armcap-api-server-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    settings_.listen = "127.0.0.1:0";
    settings_.stateDir = dir_.string();
    settings_.token = "configured-token-0123456789";
    settings_.commandTimeout_s = 0.3;
  }
  void TearDown() override { fs::remove_all(dir_); }

  httplib::Client client(const ApiServer& server) {
    httplib::Client cli("127.0.0.1", server.port());
    cli.set_bearer_token_auth(settings_.token.c_str());
    return cli;
  }

  fs::path dir_;
  ApiSettings settings_;
  FakeBackend backend_;
};

TEST_F(ApiServerFake, ConfiguredTokenNoTokenFileAndPortFile) {
  ApiServer server(settings_, backend_);
  server.start();
  EXPECT_GT(server.port(), 0);
  EXPECT_FALSE(fs::exists(dir_ / "api.token"));  // a configured token writes no file
  std::ifstream portFile(dir_ / "api.port");
  int written = 0;
  portFile >> written;
  EXPECT_EQ(written, server.port());
  EXPECT_EQ(server.url(), "http://127.0.0.1:" + std::to_string(server.port()));
  auto cli = client(server);
  const auto started = cli.Post("/api/v1/sessions/start", "", "application/json");
  ASSERT_TRUE(started);
  EXPECT_EQ(started->status, 201);
  EXPECT_EQ(started->body, "{\"result\":\"recording\",\"session_id\":7}");
  EXPECT_EQ(cli.Delete("/api/v1/sessions/3")->status, 409);
  const auto failed = cli.Delete("/api/v1/sessions/5");  // 500 with the JSON error body
  ASSERT_TRUE(failed);
  EXPECT_EQ(failed->status, 500);
  EXPECT_EQ(failed->get_header_value("Content-Type"), "application/json");
  EXPECT_EQ(failed->body,
            "{\"detail\":\"session 5 kept: cannot remove it\",\"error\":\"internal error\"}");
  EXPECT_EQ(cli.Post("/api/v1/sessions/3/process", "", "application/json")->status, 404);
  server.stop();
  EXPECT_FALSE(fs::exists(dir_ / "api.port"));
}

// The hub's acknowledgement: only {"sessions": [{"uid", "samples"}, ...]} is read; each
// session is recorded or refused with its reason, and the backend hears of what was recorded.
TEST_F(ApiServerFake, AcknowledgementTakesOnlyItsBodyAndNamesEachRefusal) {
  std::string uid;
  {
    Storage storage((dir_ / "armcap.db").string());
    const int64_t id = storage.createSession(0, "sim", 1.8e9);
    SampleRow row;
    storage.insertSamples(id, {row});
    storage.finishSession(id, EndReason::Button, false);
    uid = storage.session(id)->uid;
  }
  ApiServer server(settings_, backend_);
  server.start();
  auto cli = client(server);
  for (const std::string bad :
       {"", "[]", "{}", "{\"sessions\": []}", "{\"sessions\": {}}", "{\"sessions\": [1]}",
        "{\"sessions\": [{\"uid\": 1, \"samples\": 1}]}",
        "{\"sessions\": [{\"uid\": \"u\", \"samples\": -1}]}",
        "{\"sessions\": [{\"uid\": \"u\", \"samples\": 1.5}]}",
        "{\"sessions\": [{\"uid\": \"u\", \"samples\": 1, \"x\": 0}]}",
        "{\"sessions\": [{\"uid\": \"u\", \"samples\": 1}], \"x\": 0}", "{\"sessions\": ["}) {
    const auto res = cli.Post("/api/v1/sessions/acknowledge", bad, "application/json");
    ASSERT_TRUE(res) << bad;
    EXPECT_EQ(res->status, 400) << bad << ": " << res->body;
  }
  EXPECT_EQ(backend_.acknowledgements, 0);
  const auto res = cli.Post("/api/v1/sessions/acknowledge",
                            "{\"sessions\": [{\"uid\": \"" + uid + "\", \"samples\": 1}, {\"uid\": \"" +
                                uid + "\", \"samples\": 2}, {\"uid\": \"nobody\", \"samples\": 1}]}",
                            "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(res->body, "{\"acknowledged\":[\"" + uid + "\"],\"refused\":[{\"reason\":\"the kiosk has "
                       "another number of samples\",\"uid\":\"" + uid + "\"},{\"reason\":\"no session "
                       "has this uid\",\"uid\":\"nobody\"}]}");
  EXPECT_EQ(backend_.acknowledgements, 1);
  server.stop();
}

TEST_F(ApiServerFake, CalibrationStartsOnceAndItsFileIs404UntilThere) {
  ApiServer server(settings_, backend_);
  server.start();
  auto cli = client(server);
  const auto none = cli.Get("/api/v1/calibration");
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 404);
  EXPECT_NE(none->body.find("no calibration"), std::string::npos) << none->body;
  const auto started = cli.Post("/api/v1/calibration", "", "application/json");
  ASSERT_TRUE(started);
  EXPECT_EQ(started->status, 202);
  EXPECT_NE(started->body.find("\"calibrating\""), std::string::npos) << started->body;
  const auto again = cli.Post("/api/v1/calibration", "", "application/json");
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 409);
  EXPECT_EQ(cli.Post("/api/v1/calibration", "{\"x\": 1}", "application/json")->status, 400);
  backend_.mountingFile = "{\"format\": \"armcap-mounting\"}";
  const auto got = cli.Get("/api/v1/calibration");
  ASSERT_TRUE(got);
  EXPECT_EQ(got->status, 200);
  EXPECT_EQ(got->body, *backend_.mountingFile);
  httplib::Client anonymous("127.0.0.1", server.port());
  EXPECT_EQ(anonymous.Post("/api/v1/calibration", "", "application/json")->status, 401);
  server.stop();
}

TEST_F(ApiServerFake, UnansweredCommandIs503AfterTheTimeoutAndALateReplyIsHarmless) {
  ApiServer server(settings_, backend_);
  server.start();
  auto cli = client(server);
  const auto t0 = std::chrono::steady_clock::now();
  const auto res = cli.Post("/api/v1/sessions/stop", "", "application/json");
  const double waited_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 503);
  EXPECT_NE(res->body.find("did not answer"), std::string::npos) << res->body;
  EXPECT_GE(waited_s, 0.29);
  EXPECT_LT(waited_s, 3.0);  // bounded by the timeout, not by the hung loop
  ASSERT_TRUE(backend_.pendingStop);
  backend_.pendingStop({CommandOutcome::Accepted, "", 1});  // the loop answers too late
  EXPECT_EQ(cli.Get("/api/v1/status")->status, 200);
  server.stop();
  backend_.pendingStop({CommandOutcome::Accepted, "", 1});  // ... even after the server stopped
}

TEST_F(ApiServerFake, StopEndsAWaitingRequestAt503) {
  settings_.commandTimeout_s = 30;
  ApiServer server(settings_, backend_);
  server.start();
  int status = 0;
  std::string body;
  std::thread caller([&] {
    auto cli = client(server);
    const auto res = cli.Post("/api/v1/sessions/stop", "", "application/json");
    if (res) {
      status = res->status;
      body = res->body;
    }
  });
  while (!backend_.stopRequested) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const auto t0 = std::chrono::steady_clock::now();
  server.stop();
  caller.join();
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
  EXPECT_EQ(status, 503);
  EXPECT_NE(body.find("stopping"), std::string::npos) << body;
}

// RFC 7235: the scheme name is case-insensitive and followed by one or more spaces; the
// review found "bearer TOKEN" (as some clients send it) refused with 401. (Whitespace in
// front of the value is not part of it, RFC 7230 3.2: httplib drops it, rightly.)
TEST_F(ApiServerFake, BearerSchemeIsCaseInsensitiveAndTheTokenExact) {
  ApiServer server(settings_, backend_);
  server.start();
  httplib::Client cli("127.0.0.1", server.port());
  const std::string& token = settings_.token;
  auto statusWith = [&](const std::string& authorization) {
    const auto res = cli.Get("/api/v1/status", {{"Authorization", authorization}});
    return res ? res->status : -1;
  };
  for (const std::string& accepted :
       std::vector<std::string>{"Bearer " + token, "bearer " + token, "BEARER " + token,
                                "bEaReR " + token, "Bearer  " + token, "bearer    " + token})
    EXPECT_EQ(statusWith(accepted), 200) << accepted;
  for (const std::string& refused : std::vector<std::string>{
           "Bearer" + token, "Bearer", "Bearer ", "bearer   ", "Bearer\t" + token,
           "Bearerx " + token, "Bear " + token, "Basic " + token, "Bearer " + token + "x",
           "Bearer " + token.substr(1), "Bearer " + token + " " + token, "beärer " + token, token})
    EXPECT_EQ(statusWith(refused), 401) << refused;
  EXPECT_EQ(cli.Get("/api/v1/status")->status, 401);  // no header at all
}

// What start() threw ("" when it started).
std::string startError(ApiServer& server) {
  try {
    server.start();
  } catch (const ApiError& e) {
    return e.what();
  }
  return "";
}

// armcapd retries a failed start on the same server every 10 s: the reason names what bind()
// said (the daemon logs each distinct one), and a later start() works once the cause is gone.
TEST_F(ApiServerFake, FailedStartSaysWhyAndALaterStartOnTheSameServerListens) {
  HeldPort held;
  settings_.listen = "127.0.0.1:" + std::to_string(held.port());
  ApiServer server(settings_, backend_);
  EXPECT_EQ(startError(server),
            "[api] listen " + settings_.listen + ": cannot bind: Address already in use");
  EXPECT_FALSE(fs::exists(dir_ / "api.port"));
  held.release();
  server.start();
  EXPECT_EQ(server.port(), held.port());
  auto cli = client(server);
  EXPECT_EQ(cli.Get("/api/v1/status")->status, 200);
  const auto put = cli.Put("/api/v1/status", "", "application/json");
  ASSERT_TRUE(put);
  EXPECT_EQ(put->status, 405);
  EXPECT_EQ(put->get_header_value("Allow"), "GET");
  server.stop();

  // An address the box does not have (yet): TEST-NET-1 of RFC 5737 is never local.
  settings_.listen = "192.0.2.1:0";
  ApiServer lan(settings_, backend_);
  EXPECT_EQ(startError(lan),
            "[api] listen 192.0.2.1:0: cannot bind: Cannot assign requested address");
}

TEST_F(ApiServerFake, BadListenAndTlsSettingsAreOneLineErrors) {
  for (const char* listen : {"8080", "127.0.0.1:", "127.0.0.1:99999", ":80", "127.0.0.1:8o"}) {
    settings_.listen = listen;
    ApiServer server(settings_, backend_);
    EXPECT_THROW(server.start(), ApiError) << listen;
  }
  settings_.listen = "127.0.0.1:0";
  settings_.tlsCert = (dir_ / "missing.pem").string();
  {
    ApiServer server(settings_, backend_);
    EXPECT_THROW(server.start(), ApiError);  // only one of the pair
  }
  settings_.tlsKey = (dir_ / "missing-key.pem").string();
  std::ofstream(dir_ / "missing.pem") << "not a certificate\n";
  std::ofstream(dir_ / "missing-key.pem") << "not a key\n";
  ApiServer server(settings_, backend_);
  try {
    server.start();
    FAIL() << "garbage PEM files accepted";
  } catch (const ApiError& e) {
    EXPECT_NE(std::string(e.what()).find("not a matching PEM"), std::string::npos) << e.what();
  }
}

}  // namespace
