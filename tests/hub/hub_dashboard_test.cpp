// The clinic dashboard of the real armcap-hub daemon over HTTPS, on a database this test
// fills through HubDatabase (the fixture's real PostgreSQL): clinic users made by
// --add-user, logins by cookie, every patient at a glance with the numbers the stored
// sessions give, one patient's progress, one session; bad input is a 4xx and changes nothing.
#include "hub_harness.h"

#include <armcap/daemon/hub/hub_database.h>

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

using namespace armcap::daemon;
using namespace armcap::test;
using json = nlohmann::json;

namespace {

constexpr const char* kPassword = "correct horse battery";

HubKiosk kiosk(const std::string& name, const std::string& patient) {
  HubKiosk k;
  k.name = name;
  k.patient = patient;
  k.url = "http://127.0.0.1:1";
  return k;
}

// A processed session with three measures (median, smallest real difference) and a short
// angle series.
PulledSession session(const std::string& uid, int64_t id, double flexionRom, double sparc,
                      double movementTime) {
  PulledSession s;
  s.info.uid = uid;
  s.info.id = id;
  s.info.changeNumber = id;
  s.info.state = SessionState::Done;
  s.info.startedAt = "2026-12-12T07:01:02Z";
  s.info.duration_s = 0.1;
  s.samples.emplace();
  s.result.emplace();
  s.result->angles = {AngleRow{0.0, {10.25, 20.5, kMissing, 90}},
                      AngleRow{1.0 / 30, {11.0 / 3.0, 21.0, 5.0, 89.5}}};
  s.result->joints = {JointSummary{"elbow_flexion", 89.5, 90, 0.5, 15},
                      JointSummary{"shoulder_flexion", 10.25, 11.0 / 3.0 + 10, flexionRom, 40}};
  SessionMetricsRow m;
  m.status = "ok";
  m.reliableFraction = 0.75;
  m.movements = 2;
  m.measuredMovements = 1;
  m.measures = {{"shoulder_flexion_rom", flexionRom, 3.0, 1},
                {"sparc", sparc, 0.5, 1},
                {"movement_time", movementTime, 0.1, 1}};
  m.movementRows = {MovementRow{1, 0.5, 1.5, "measured", {{"sparc", sparc}}},
                    MovementRow{2, 2.0, 2.5, "unreliable", {}}};
  s.result->metrics = m;
  return s;
}

struct Reply {
  int status = 0;
  std::string body;
  std::string setCookie;
  json parsed() const { return json::parse(body, nullptr, false); }
};

class Dashboard {
 public:
  Dashboard(int port, const std::string& caCert) : cli_("https://127.0.0.1:" + std::to_string(port)) {
    cli_.set_ca_cert_path(caCert.c_str());
    cli_.enable_server_certificate_verification(true);
    cli_.set_connection_timeout(10);
    cli_.set_read_timeout(30);
  }
  std::string cookie;  // "armcap_hub_login=..." sent with every request when set

  Reply get(const std::string& path) { return reply(cli_.Get(path.c_str(), headers())); }
  Reply post(const std::string& path, const std::string& body) {
    return reply(cli_.Post(path.c_str(), headers(), body, "application/json"));
  }

 private:
  httplib::Headers headers() const {
    return cookie.empty() ? httplib::Headers{} : httplib::Headers{{"Cookie", cookie}};
  }
  static Reply reply(const httplib::Result& res) {
    Reply r;
    if (!res) return r;
    r.status = res->status;
    r.body = res->body;
    r.setCookie = res->get_header_value("Set-Cookie");
    return r;
  }
  httplib::Client cli_;
};

}  // namespace

TEST(HubDashboard, CliniciansLogInAndSeeEveryPatientProgressAndSessionFromTheDatabase) {
  ARMCAP_REQUIRE_TEST_POSTGRES(server);
  if (std::system("command -v openssl >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "openssl is missing: cannot make a certificate (deploy/bootstrap.sh installs it)";
  const std::string conn = freshDatabase(server, "hub_dashboard");
  const std::string ann1 = "0b5c7a58-1f1e-4c43-9a55-2d7e1b7c1a11",
                    ann2 = "0b5c7a58-1f1e-4c43-9a55-2d7e1b7c1a12",
                    ann3 = "0b5c7a58-1f1e-4c43-9a55-2d7e1b7c1a13",
                    bob1 = "0b5c7a58-1f1e-4c43-9a55-2d7e1b7c1a21";
  {
    HubDatabase db(conn);
    db.registerKiosk(kiosk("ann", "Ann B."));
    db.registerKiosk(kiosk("bob", "Bob C."));
    db.registerKiosk(kiosk("cid", "Cid D."));
    const int64_t pull = db.beginPull("ann", "demand", 0);
    db.storeSession("ann", pull, session(ann1, 1, 70, -2.5, 3.5));
    db.storeSession("ann", pull, session(ann2, 2, 80, -2.0, 3.0));
    db.storeSession("ann", pull, session(ann3, 3, 90, -1.8, 2.5));
    db.storeSession("bob", db.beginPull("bob", "demand", 0), session(bob1, 1, 60, -3, 4));
    db.setKioskStatus("bob", R"({"state": "fault", "fault": "camera lost: no frames for 5 s"})");
    db.setKioskStatus("cid", R"({"state": "idle", "fault": "", "mounting": {"camera_check": {"moved": true}}})");
  }
  // Ann: 40, 2 and 0 days ago (3 days with a session in 90, 2 in the last 7); Ann and Cid
  // pulled just now, Bob two days ago (silent after a day).
  runSql(conn, "UPDATE sessions SET started_at = now() - interval '40 days' WHERE uid = '" + ann1 + "'");
  runSql(conn, "UPDATE sessions SET started_at = now() - interval '2 days' WHERE uid = '" + ann2 + "'");
  runSql(conn, "UPDATE sessions SET started_at = now() - interval '1 minute' WHERE uid = '" + ann3 + "'");
  runSql(conn, "UPDATE kiosks SET last_success_at = now() WHERE name IN ('ann', 'cid')");
  runSql(conn, "UPDATE kiosks SET last_success_at = now() - interval '2 days' WHERE name = 'bob'");

  HubProcess hub(conn);
  const std::string cert = (hub.dir() / "cert.pem").string(), key = (hub.dir() / "key.pem").string();
  ASSERT_TRUE(makeSelfSignedCertificate(cert, key));
  const auto writeConfig = [&](const std::string& dashboardLines) {
    std::ofstream(hub.dir() / "hub.toml") << "[hub]\ndatabase = \"" << conn
                                          << "\"\nmetrics_listen = \"\"\n" << dashboardLines;
  };
  // Plain HTTP beyond loopback, half a certificate: refused with one line naming the key.
  std::string out, err;
  writeConfig("dashboard_listen = \"0.0.0.0:0\"\n");
  EXPECT_EQ(hub.command({"--check-config"}, out, err), 1);
  EXPECT_NE(err.find("dashboard_listen: without dashboard_certificate and dashboard_key"), std::string::npos) << err;
  writeConfig("dashboard_listen = \"127.0.0.1:0\"\ndashboard_certificate = \"" + cert + "\"\n");
  EXPECT_EQ(hub.command({"--check-config"}, out, err), 1);
  EXPECT_NE(err.find("dashboard_key: HTTPS needs both"), std::string::npos) << err;
  // A certificate as its own key does not load: the daemon stops at once with one line.
  writeConfig("dashboard_listen = \"127.0.0.1:0\"\ndashboard_certificate = \"" + cert +
              "\"\ndashboard_key = \"" + cert + "\"\n");
  EXPECT_EQ(hub.command({}, out, err), 1);
  EXPECT_NE(err.find("not a matching PEM certificate and private key"), std::string::npos) << err;
  writeConfig("dashboard_listen = \"127.0.0.1:0\"\ndashboard_certificate = \"" + cert +
              "\"\ndashboard_key = \"" + key + "\"\nsilent_after_h = 24\n");

  // Clinic users: made with the password on stdin; short passwords and odd names refused.
  EXPECT_EQ(hub.command({"--add-user", "nurse"}, out, err, std::string(kPassword) + "\n"), 0) << err;
  EXPECT_EQ(out, "clinic user nurse: added\n");
  EXPECT_EQ(hub.command({"--add-user", "nurse"}, out, err, "first password\n"), 0) << err;
  EXPECT_EQ(out, "clinic user nurse: password changed\n");
  EXPECT_EQ(hub.command({"--add-user", "nurse"}, out, err, std::string(kPassword) + "\n"), 0) << err;
  EXPECT_EQ(hub.command({"--add-user", "short"}, out, err, "tiny\n"), 1);
  EXPECT_NE(err.find("shorter than 10 characters"), std::string::npos) << err;
  EXPECT_EQ(hub.command({"--add-user", "no body"}, out, err, std::string(kPassword) + "\n"), 2);
  EXPECT_EQ(hub.command({"--add-user", "x", "--once"}, out, err, std::string(kPassword) + "\n"), 2);
  EXPECT_EQ(hub.command({"--remove-user", "nobody"}, out, err), 1);
  EXPECT_EQ(queryValue(conn, "SELECT string_agg(name, ',') FROM clinic_users"), "nurse");
  EXPECT_EQ(queryValue(conn, "SELECT left(password_hash, 3) FROM clinic_users"), "$y$");

  ASSERT_TRUE(hub.start());
  const int port = hub.loggedPort("hub: dashboard on https://127.0.0.1:");
  ASSERT_GT(port, 0) << hub.log();
  Dashboard web(port, cert);

  // The pages' files need no login, every answer with data does.
  const Reply page = web.get("/");
  EXPECT_EQ(page.status, 200);
  EXPECT_NE(page.body.find("<title>armcap clinic</title>"), std::string::npos);
  EXPECT_EQ(web.get("/plot.js").status, 200);
  EXPECT_EQ(web.get("/style.css").status, 200);
  for (const char* path : {"/api/patients", "/api/patients/ann", "/api/me",
                           "/api/sessions/0b5c7a58-1f1e-4c43-9a55-2d7e1b7c1a11"})
    EXPECT_EQ(web.get(path).status, 401) << path;
  web.cookie = "armcap_hub_login=" + std::string(64, 'a');
  EXPECT_EQ(web.get("/api/patients").status, 401);
  web.cookie.clear();

  // Wrong passwords, unknown users, bad bodies: 4xx, no cookie.
  EXPECT_EQ(web.post("/api/login", R"({"name": "nurse", "password": "wrong password"})").status, 401);
  EXPECT_EQ(web.post("/api/login", R"({"name": "nobody", "password": "correct horse battery"})").status, 401);
  EXPECT_EQ(web.post("/api/login", R"({"name": "nurse", "password": "correct horse battery\u0000x"})").status, 401);
  EXPECT_EQ(web.post("/api/login", R"({"name": "nurse\n<6>forged", "password": "x"})").status, 401);
  EXPECT_EQ(web.post("/api/login", R"({"name": "nurse"})").status, 400);
  EXPECT_EQ(web.post("/api/login", "name=nurse").status, 400);
  EXPECT_EQ(web.post("/api/login", std::string(8000, '{')).status, 413);
  EXPECT_EQ(web.get("/api/login").status, 405);
  EXPECT_EQ(queryValue(conn, "SELECT count(*) FROM clinic_logins"), "0");
  // A name with a line break cannot forge a log line.
  EXPECT_TRUE(hub.waitForLog("refused a login as an impossible user name", 10)) << hub.log();
  EXPECT_EQ(hub.log().find("forged"), std::string::npos) << hub.log();

  const Reply login = web.post("/api/login", json{{"name", "nurse"}, {"password", kPassword}}.dump());
  ASSERT_EQ(login.status, 200) << login.body;
  EXPECT_NE(login.setCookie.find("HttpOnly"), std::string::npos) << login.setCookie;
  EXPECT_NE(login.setCookie.find("Secure"), std::string::npos) << login.setCookie;
  EXPECT_NE(login.setCookie.find("SameSite=Strict"), std::string::npos) << login.setCookie;
  EXPECT_NE(login.setCookie.find("Max-Age=43200"), std::string::npos) << login.setCookie;  // 12 h default
  const std::string token = login.setCookie.substr(17, 64);
  ASSERT_EQ(login.setCookie.substr(0, 17), "armcap_hub_login=");
  ASSERT_EQ(token.find_first_not_of("0123456789abcdef"), std::string::npos) << login.setCookie;
  // Only the token's SHA-256 is stored.
  EXPECT_EQ(queryValue(conn, "SELECT count(*) FROM clinic_logins WHERE token_sha256 = encode(sha256('" +
                                 token + "'), 'hex') AND user_name = 'nurse'"),
            "1");
  EXPECT_EQ(queryValue(conn, "SELECT count(*) FROM clinic_logins WHERE token_sha256 = '" + token + "'"), "0");
  web.cookie = "armcap_hub_login=" + token;
  EXPECT_EQ(web.get("/api/me").parsed()["user"], "nurse");

  // All patients at a glance.
  const json patients = web.get("/api/patients").parsed();
  ASSERT_TRUE(patients.is_object()) << patients;
  EXPECT_EQ(patients["silent_after_h"].get<double>(), 24);
  ASSERT_EQ(patients["patients"].size(), 3u) << patients;
  const json& ann = patients["patients"][0];
  const json& bob = patients["patients"][1];
  const json& cid = patients["patients"][2];
  EXPECT_EQ(ann["patient"], "Ann B.");
  EXPECT_EQ(ann["sessions"], 3);
  EXPECT_EQ(ann["last_session"]["uid"], ann3);
  EXPECT_EQ(ann["last_session"]["state"], "done");
  EXPECT_EQ(ann["days_with_session_last_7"], 2);
  EXPECT_EQ(ann["days_with_session_last_30"], 2);
  EXPECT_EQ(ann["silent"], false);
  EXPECT_TRUE(ann["fault"].is_null());
  EXPECT_EQ(ann["camera_moved"], false);
  // Latest against the one before: 90 vs 80 (SRD 3) up, -1.8 vs -2.0 (SRD 0.5) steady,
  // 2.5 vs 3.0 (SRD 0.1) down.
  EXPECT_EQ(ann["trends"]["shoulder_flexion_rom"]["trend"], "up");
  EXPECT_EQ(ann["trends"]["shoulder_flexion_rom"]["latest"].get<double>(), 90);
  EXPECT_EQ(ann["trends"]["shoulder_flexion_rom"]["previous"].get<double>(), 80);
  EXPECT_EQ(ann["trends"]["sparc"]["trend"], "steady");
  EXPECT_EQ(ann["trends"]["sparc"]["previous"].get<double>(), -2.0);
  EXPECT_EQ(ann["trends"]["movement_time"]["trend"], "down");
  EXPECT_EQ(ann["trends"]["movement_time"]["smallest_real_difference"].get<double>(), 0.1);
  EXPECT_EQ(bob["silent"], true);
  EXPECT_EQ(bob["fault"], "camera lost: no frames for 5 s");
  EXPECT_EQ(bob["kiosk_state"], "fault");
  EXPECT_TRUE(bob["trends"]["sparc"]["trend"].is_null());  // one session: nothing to compare
  EXPECT_EQ(cid["camera_moved"], true);
  EXPECT_EQ(cid["silent"], false);
  EXPECT_EQ(cid["sessions"], 0);
  EXPECT_TRUE(cid["last_session"].is_null());

  // One patient's progress, oldest first, with the adherence calendar's days.
  const json progress = web.get("/api/patients/ann").parsed();
  ASSERT_EQ(progress["sessions"].size(), 3u) << progress;
  EXPECT_EQ(progress["sessions"][0]["uid"], ann1);
  EXPECT_EQ(progress["sessions"][2]["uid"], ann3);
  EXPECT_EQ(progress["sessions"][1]["metrics"]["median"]["sparc"].get<double>(), -2.0);
  EXPECT_EQ(progress["sessions"][1]["metrics"]["smallest_real_difference"]["shoulder_flexion_rom"].get<double>(), 3.0);
  EXPECT_EQ(progress["sessions"][2]["range_deg"]["shoulder_flexion"].get<double>(), 90);
  EXPECT_EQ(progress["adherence"]["session_days"].size(), 3u);
  EXPECT_EQ(progress["adherence"]["days_with_session_last_30"], 2);
  EXPECT_EQ(progress["adherence"]["days_with_session_last_90"], 3);
  EXPECT_EQ(web.get("/api/patients/cid").parsed()["sessions"].size(), 0u);

  // One session: its angles bit for bit, NULL as null, joints, measures, movements.
  const json one = web.get("/api/sessions/" + ann2).parsed();
  ASSERT_TRUE(one.is_object());
  EXPECT_EQ(one["patient"], "Ann B.");
  EXPECT_EQ(one["kiosk_session_id"], 2);
  ASSERT_EQ(one["series"]["time_s"].size(), 2u) << one;
  EXPECT_EQ(one["series"]["time_s"][1].get<double>(), 1.0 / 30);
  EXPECT_EQ(one["series"]["angles_deg"]["shoulder_flexion"][1].get<double>(), 11.0 / 3.0);
  EXPECT_TRUE(one["series"]["angles_deg"]["shoulder_rotation"][0].is_null());
  EXPECT_EQ(one["joints"].size(), 2u);
  EXPECT_EQ(one["joints"][1]["range_deg"].get<double>(), 80);
  EXPECT_EQ(one["measures"].size(), 3u);
  EXPECT_EQ(one["metrics"]["measured_movements"], 1);
  ASSERT_EQ(one["movements"].size(), 2u);
  EXPECT_EQ(one["movements"][1]["status"], "unreliable");

  // Bad addresses: 4xx with one JSON error line.
  EXPECT_EQ(web.get("/api/patients/no%20body").status, 400);
  EXPECT_EQ(web.get("/api/patients/" + std::string(65, 'a')).status, 400);
  EXPECT_EQ(web.get("/api/patients/nobody").status, 404);
  EXPECT_EQ(web.get("/api/sessions/not-a-uid").status, 400);
  EXPECT_EQ(web.get("/api/sessions/0b5c7a58-1f1e-4c43-9a55-2d7e1b7c1aff").status, 404);
  EXPECT_EQ(web.post("/api/patients", "{}").status, 405);
  EXPECT_EQ(web.get("/etc/passwd").status, 404);
  EXPECT_EQ(web.get("/api/nothing").status, 404);
  EXPECT_EQ(web.get("/api/sessions/not-a-uid").parsed()["error"], "not a session uid (8-4-4-4-12 hex digits)");

  // Logging out ends the login; an expired one is refused.
  const Reply logout = web.post("/api/logout", "");
  EXPECT_EQ(logout.status, 200);
  EXPECT_NE(logout.setCookie.find("Max-Age=0"), std::string::npos) << logout.setCookie;
  EXPECT_EQ(web.get("/api/patients").status, 401);
  web.cookie.clear();
  const Reply again = web.post("/api/login", json{{"name", "nurse"}, {"password", kPassword}}.dump());
  ASSERT_EQ(again.status, 200);
  web.cookie = "armcap_hub_login=" + again.setCookie.substr(17, 64);
  EXPECT_EQ(web.get("/api/patients").status, 200);
  runSql(conn, "UPDATE clinic_logins SET expires_at = now() - interval '1 second'");
  EXPECT_EQ(web.get("/api/patients").status, 401);
  // A removed user's logins go with it.
  EXPECT_EQ(hub.command({"--remove-user", "nurse"}, out, err), 0) << err;
  EXPECT_EQ(queryValue(conn, "SELECT count(*) FROM clinic_logins"), "0");

  // Nothing stored was touched by any of it.
  EXPECT_EQ(queryValue(conn, "SELECT count(*) FROM sessions"), "4");
  EXPECT_EQ(queryValue(conn, "SELECT count(*) FROM angles"), "8");
  EXPECT_EQ(hub.terminate(), 0) << hub.log();
}
