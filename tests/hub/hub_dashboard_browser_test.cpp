// The clinic dashboard in a real headless Chromium (tests/hub/dashboard_browser.py, the
// DevTools protocol) against the real armcap-hub over HTTPS, holding what it pulled from
// three real armcapd kiosks (sim camera and button): the clinician logs in, sees the three
// patients, opens one patient's progress and one of their sessions, and what each view shows
// is the hub's database's. Skips when chromium, python3 or openssl is missing.
#include "hub_harness.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>

using namespace armcap::test;
using json = nlohmann::json;

namespace {

// A command's standard output and exit code.
int run(const std::string& command, std::string& out) {
  out.clear();
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return -1;
  char buffer[4096];
  for (size_t n; (n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;) out.append(buffer, n);
  const int status = ::pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

}  // namespace

TEST(HubDashboardBrowser, ClinicianLogsInSeesThreePatientsAProgressAndASession) {
  ARMCAP_REQUIRE_TEST_POSTGRES(server);
  for (const char* tool : {"chromium", "python3", "openssl"})
    if (std::system((std::string("command -v ") + tool + " >/dev/null 2>&1").c_str()) != 0)
      GTEST_SKIP() << tool << " is missing (deploy/bootstrap.sh installs it)";
  const std::string db = freshDatabase(server, "hub_dashboard_browser");
  Kiosk a("a"), b("b"), c("c");
  ASSERT_TRUE(Kiosk::startAll({&a, &b, &c})) << a.daemon().log() << b.daemon().log() << c.daemon().log();
  recordOnEach({&a, &b, &c}, 1.5);

  HubProcess hub(db);
  const std::string cert = (hub.dir() / "cert.pem").string(), key = (hub.dir() / "key.pem").string();
  ASSERT_TRUE(makeSelfSignedCertificate(cert, key));
  std::string spki;
  ASSERT_EQ(run("openssl x509 -pubkey -noout -in " + cert + " | openssl pkey -pubin -outform der"
                " | openssl dgst -sha256 -binary | base64", spki), 0);
  while (!spki.empty() && spki.back() == '\n') spki.pop_back();
  hub.hubSettings += "dashboard_listen = \"127.0.0.1:0\"\ndashboard_certificate = \"" + cert +
                     "\"\ndashboard_key = \"" + key + "\"\n";
  hub.writeConfig({&a, &b, &c});
  std::string out, err;
  ASSERT_EQ(hub.once(out, err), 0) << out << err;
  const std::string password = "a clinic password";
  ASSERT_EQ(hub.command({"--add-user", "nurse"}, out, err, password + "\n"), 0) << err;
  const std::string passwordFile = (hub.dir() / "password").string();
  std::ofstream(passwordFile) << password << "\n";
  ASSERT_TRUE(hub.start());
  const int port = hub.loggedPort("hub: dashboard on https://127.0.0.1:");
  ASSERT_GT(port, 0) << hub.log();

  const std::string artefacts = std::string(ARMCAP_BINARY_DIR) + "/tests/hub/dashboard_browser";
  std::string seenText;
  const int code = run(std::string("python3 ") + HUB_DASHBOARD_BROWSER_SCRIPT + " https://127.0.0.1:" +
                           std::to_string(port) + "/ nurse " + passwordFile + " " + spki + " " + artefacts,
                       seenText);
  if (code == 77) GTEST_SKIP() << seenText;
  ASSERT_EQ(code, 0) << seenText << "\n" << hub.log();
  const json seen = json::parse(seenText, nullptr, false);
  ASSERT_TRUE(seen.is_object()) << seenText;

  // Nothing before the login; after it the three patients with one session each, as the
  // database holds them; the login cookie is out of the page's scripts' reach (HttpOnly).
  EXPECT_EQ(seen["patients_before_login"], 0);
  EXPECT_EQ(seen["user"], "nurse");
  EXPECT_EQ(seen["login_cookie_visible_to_script"], false);
  ASSERT_EQ(seen["patients"].size(), 3u) << seen;
  for (size_t i = 0; i < 3; ++i) {
    const json& p = seen["patients"][i];
    const std::string name = std::string(1, static_cast<char>('a' + i));
    EXPECT_EQ(p["kiosk"], name);
    EXPECT_EQ(p["name"], "Patient " + name);
    EXPECT_EQ(p["count"], "1");
    EXPECT_EQ(p["adherence"], "1 / 1");
    EXPECT_NE(p["last"].get<std::string>().find("(done)"), std::string::npos) << p;
    EXPECT_EQ(p["flags"], json::array({"ok"})) << p;  // pulled just now, idle, camera in place
  }
  EXPECT_EQ(queryValue(db, "SELECT string_agg(status->>'state', ',' ORDER BY name) FROM kiosks"),
            "idle,idle,idle");

  // Patient a's progress: the five measures plotted, one point each where the session has a
  // median, one day of 90 filled; its one session listed.
  const json& progress = seen["progress"];
  EXPECT_EQ(progress["kiosk"], "#/patient/a");
  EXPECT_EQ(progress["title"], "Patient a (kiosk a)");
  EXPECT_EQ(progress["figures"].size(), 5u) << progress;
  EXPECT_EQ(progress["points"].get<int>(),
            std::stoi(queryValue(db, "SELECT count(*) FROM session_measures m JOIN sessions s ON s.uid = m.session_uid"
                                     " WHERE s.kiosk = 'a' AND m.median IS NOT NULL AND m.measure IN"
                                     " ('shoulder_flexion_rom', 'elbow_flexion_rom', 'movement_time', 'sparc',"
                                     " 'shoulder_displacement')")));
  EXPECT_EQ(progress["session_days"], 1);
  const std::string uid = queryValue(db, "SELECT uid FROM sessions WHERE kiosk = 'a'");
  EXPECT_EQ(progress["sessions"], json::array({uid}));

  // The session: four angle traces, no NaN drawn, a row per joint, measure and movement the
  // hub holds.
  const json& session = seen["session"];
  EXPECT_EQ(session["uid"], uid);
  EXPECT_EQ(session["title"], "Patient a: session 1 — done");
  EXPECT_EQ(session["traces"], json::array({"shoulder_flexion", "shoulder_abduction", "shoulder_rotation",
                                            "elbow_flexion"}));
  EXPECT_EQ(session["nan_in_paths"], false);
  EXPECT_EQ(session["joints"], 4);
  EXPECT_EQ(std::to_string(session["measures"].get<int>()),
            queryValue(db, "SELECT count(*) FROM session_measures WHERE session_uid = '" + uid + "'"));
  EXPECT_EQ(std::to_string(session["movements"].get<int>()),
            queryValue(db, "SELECT count(*) FROM movements WHERE session_uid = '" + uid + "'"));
  // Logged out, the hub answers the same browser 401.
  EXPECT_EQ(seen["after_logout_status"], 401);
  EXPECT_EQ(hub.terminate(), 0) << hub.log();
}
