// armcap-hub's database layer on the real PostgreSQL server of the fixture, without kiosks:
// migrations, idempotent stores, uid ownership, interrupted pulls, backoff bookkeeping.
#include <armcap/daemon/hub/hub_database.h>

#include "test_postgres.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace armcap::daemon;
using namespace armcap::test;

namespace {

HubKiosk kiosk(const std::string& name) {
  HubKiosk k;
  k.name = name;
  k.patient = "P " + name;
  k.url = "http://127.0.0.1:1";
  return k;
}

PulledSession session(const std::string& uid, int64_t id, int64_t change) {
  PulledSession s;
  s.info.uid = uid;
  s.info.id = id;
  s.info.changeNumber = change;
  s.info.state = SessionState::Done;
  s.info.startedAt = "2026-12-12T07:01:02Z";
  s.info.duration_s = 0.1;
  s.samples.emplace();
  for (int f = 0; f < 3; ++f) {
    SampleRow r;
    r.frameNumber = f;
    r.deviceTime_s = f / 30.0;
    r.hostTime_s = 1000 + f / 30.0;
    r.markers[1].position_m = {0.1 * f, 1.0 / 3.0, 1.5};  // others missing: NULL
    r.markers[1].state = 2;
    s.samples->push_back(r);
  }
  s.info.sampleCount = 3;
  s.result.emplace();
  s.result->angles = {AngleRow{0.0, {1.0 / 7.0, kMissing, -2.5e-300, 90}}};
  SessionMetricsRow m;
  m.status = "ok";
  m.reliableFraction = 0.75;
  m.movements = 1;
  m.measuredMovements = 1;
  m.measures = {{"sparc", -1.5, kMissing, 1}};
  m.movementRows = {MovementRow{1, 0.5, 1.5, "measured", {{"sparc", -1.5}, {"tab\there", 2.0}}}};
  s.result->metrics = m;
  return s;
}

}  // namespace

TEST(HubDatabase, MigratesOnceAndRefusesANewerSchema) {
  ARMCAP_REQUIRE_TEST_POSTGRES(server);
  const std::string db = freshDatabase(server, "hub_db_migrate");
  {
    HubDatabase first(db);
    EXPECT_EQ(first.schemaVersion(), HubDatabase::currentSchemaVersion());
  }
  HubDatabase again(db);  // a second open finds the schema in place
  EXPECT_EQ(queryValue(db, "SELECT count(*) FROM hub_schema"),
            std::to_string(HubDatabase::currentSchemaVersion()));
  runSql(db, "INSERT INTO hub_schema(version) VALUES(" +
                 std::to_string(HubDatabase::currentSchemaVersion() + 1) + ")");
  try {
    HubDatabase newer(db);
    FAIL() << "a newer schema was opened";
  } catch (const HubDatabaseError& e) {
    EXPECT_NE(std::string(e.what()).find("is newer than this armcap-hub"), std::string::npos) << e.what();
  }
}

TEST(HubDatabase, UnreachableServerIsOneClearError) {
  try {
    HubDatabase db("host=/nonexistent-armcap dbname=x connect_timeout=2");
    FAIL();
  } catch (const HubDatabaseError& e) {
    EXPECT_TRUE(e.connectionLost());
    EXPECT_NE(std::string(e.what()).find("hub database: cannot connect:"), std::string::npos) << e.what();
  }
}

TEST(HubDatabase, StoringASessionTwiceKeepsOneCopyWithExactValuesAndMovesTheCursor) {
  ARMCAP_REQUIRE_TEST_POSTGRES(server);
  const std::string conn = freshDatabase(server, "hub_db_store");
  HubDatabase db(conn);
  db.registerKiosk(kiosk("a"));
  const int64_t pull = db.beginPull("a", "demand", 0);
  const PulledSession s = session("0b5c7a58-1f1e-4c43-9a55-2d7e1b7c1a01", 4, 17);
  db.storeSession("a", pull, s);
  db.storeSession("a", pull, s);
  EXPECT_EQ(queryValue(conn, "SELECT count(*) FROM sessions"), "1");
  EXPECT_EQ(queryValue(conn, "SELECT count(*) FROM samples"), "3");
  EXPECT_EQ(queryValue(conn, "SELECT count(*) FROM angles"), "1");
  EXPECT_EQ(db.kioskState("a").cursor, 17);
  EXPECT_EQ(db.storedSampleCount(s.info.uid), std::optional<int64_t>(3));
  EXPECT_EQ(db.storedSampleCount("0b5c7a58-1f1e-4c43-9a55-2d7e1b7c1a02"), std::nullopt);
  // Values bit for bit; NaN as NULL; a tab in a name survives COPY.
  const auto angle = queryRows(conn, "SELECT shoulder_flexion_deg, shoulder_abduction_deg,"
                                     " shoulder_rotation_deg FROM angles");
  EXPECT_EQ(std::strtod(angle[0][0]->c_str(), nullptr), 1.0 / 7.0);
  EXPECT_FALSE(angle[0][1]);
  EXPECT_EQ(std::strtod(angle[0][2]->c_str(), nullptr), -2.5e-300);
  EXPECT_EQ(std::strtod(queryValue(conn, "SELECT elbow_y_m FROM samples WHERE frame = 2").c_str(), nullptr),
            1.0 / 3.0);
  EXPECT_EQ(queryValue(conn, "SELECT count(*) FROM samples WHERE shoulder_x_m IS NULL"), "3");
  EXPECT_EQ(queryValue(conn, "SELECT value FROM movement_measures WHERE measure = E'tab\\there'"), "2");
  EXPECT_EQ(queryValue(conn, "SELECT smallest_real_difference IS NULL FROM session_measures"), "t");
  // A later state without samples or result keeps the stored ones; the cursor never goes back.
  PulledSession later = s;
  later.samples.reset();
  later.result.reset();
  later.info.changeNumber = 5;
  db.storeSession("a", pull, later);
  EXPECT_EQ(queryValue(conn, "SELECT count(*) FROM samples"), "3");
  EXPECT_EQ(queryValue(conn, "SELECT count(*) FROM movements"), "1");
  EXPECT_EQ(db.kioskState("a").cursor, 17);
  EXPECT_EQ(queryValue(conn, "SELECT sessions_stored FROM pulls"), "3");
}

TEST(HubDatabase, AUidHeldForAnotherKioskIsRefusedAndNothingOfItIsWritten) {
  ARMCAP_REQUIRE_TEST_POSTGRES(server);
  const std::string conn = freshDatabase(server, "hub_db_uid");
  HubDatabase db(conn);
  db.registerKiosk(kiosk("a"));
  db.registerKiosk(kiosk("b"));
  const std::string uid = "0b5c7a58-1f1e-4c43-9a55-2d7e1b7c1a03";
  db.storeSession("a", db.beginPull("a", "demand", 0), session(uid, 1, 3));
  PulledSession clash = session(uid, 9, 8);
  clash.result->angles.push_back(AngleRow{1.0, {1, 2, 3, 4}});
  try {
    db.storeSession("b", db.beginPull("b", "demand", 0), clash);
    FAIL() << "the uid of kiosk a was stored for kiosk b";
  } catch (const HubDatabaseError& e) {
    EXPECT_NE(std::string(e.what()).find("is already held for kiosk a"), std::string::npos) << e.what();
  }
  EXPECT_EQ(queryValue(conn, "SELECT kiosk || ' ' || kiosk_session_id FROM sessions"), "a 1");
  EXPECT_EQ(queryValue(conn, "SELECT count(*) FROM angles"), "1");
  EXPECT_EQ(db.kioskState("b").cursor, 0);
}

TEST(HubDatabase, FailuresBackOffAndOnlyDeadHubsPullsAreInterrupted) {
  ARMCAP_REQUIRE_TEST_POSTGRES(server);
  const std::string conn = freshDatabase(server, "hub_db_pulls");
  HubDatabase db(conn);
  db.registerKiosk(kiosk("a"));
  const int64_t failed = db.beginPull("a", "schedule", 0);
  db.finishPull(failed, "error", "GET /api/v1/sessions: Connection", 2000000000.5);
  HubKioskState state = db.kioskState("a");
  EXPECT_EQ(state.failures, 1);
  EXPECT_NEAR(state.nextAttemptUnix_s, 2000000000.5, 1e-3);
  EXPECT_EQ(state.lastError, "GET /api/v1/sessions: Connection");
  db.finishPull(db.beginPull("a", "schedule", 0), "error", "again", 2000000001);
  EXPECT_EQ(db.kioskState("a").failures, 2);
  db.finishPull(db.beginPull("a", "demand", 0), "ok", "", 0);
  state = db.kioskState("a");
  EXPECT_EQ(state.failures, 0);
  EXPECT_EQ(state.nextAttemptUnix_s, 0);
  EXPECT_GT(state.lastSuccessUnix_s, 1.7e9);

  // A running pull of this (live) connection is not touched; one of a gone backend is.
  const int64_t mine = db.beginPull("a", "demand", 0);
  runSql(conn, "INSERT INTO pulls(kiosk, trigger, cursor_before, cursor_after, backend_pid)"
               " VALUES('a', 'schedule', 0, 0, 2147483000)");
  EXPECT_EQ(db.closeInterruptedPulls(), 1);
  const auto records = db.pulls("a", 10);
  ASSERT_EQ(records.size(), 5u);
  EXPECT_EQ(records[0].outcome, "interrupted");
  EXPECT_EQ(records[1].id, mine);
  EXPECT_EQ(records[1].outcome, "running");

  // The pull lock: one connection at a time.
  HubDatabase other(conn);
  EXPECT_TRUE(db.tryLockKiosk("a"));
  EXPECT_FALSE(other.tryLockKiosk("a"));
  EXPECT_TRUE(other.tryLockKiosk("b"));
  db.unlockKiosk("a");
  EXPECT_TRUE(other.tryLockKiosk("a"));
}

TEST(HubConfig, KiosksAndSettingsParseAndEveryMistakeIsOneLineNamingTheKey) {
  const std::string good =
      "[hub]\ndatabase = \"dbname=x\"\npull_interval_s = 60\nbackoff_initial_s = 2\n"
      "[[kiosks]]\nname = \"ann\"\npatient = \"Ann\"\nurl = \"https://10.0.0.2:8080/\"\n"
      "token_file = \"/t\"\nfingerprint = \"sha256 Fingerprint=" +
      std::string("00:11:22:33:44:55:66:77:88:99:AA:BB:CC:DD:EE:FF:00:11:22:33:44:55:66:77:88:99:aa:bb:cc:dd:ee:ff") +
      "\"\n[[kiosks]]\nname = \"bob_2\"\npatient = \"Bob\"\nurl = \"http://10.0.0.3:8080\"\ntoken_file = \"/u\"\n";
  const HubConfig c = parseHubConfig(good, "hub.toml");
  ASSERT_EQ(c.kiosks.size(), 2u);
  EXPECT_EQ(c.kiosks[0].url, "https://10.0.0.2:8080");
  EXPECT_TRUE(c.kiosks[0].pinned);
  EXPECT_EQ(c.kiosks[0].fingerprint[1], 0x11);
  EXPECT_EQ(c.kiosks[0].fingerprint[31], 0xff);
  EXPECT_EQ(fingerprintText(c.kiosks[0].fingerprint).substr(0, 8), "00:11:22");
  EXPECT_FALSE(c.kiosks[1].pinned);
  EXPECT_EQ(backoffDelay_s(c, 1), 2);
  EXPECT_EQ(backoffDelay_s(c, 3), 8);
  EXPECT_EQ(backoffDelay_s(c, 40), 3600);

  auto error = [](const std::string& text) {
    try {
      parseHubConfig(text, "hub.toml");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string kiosk = "[[kiosks]]\nname = \"a\"\npatient = \"A\"\ntoken_file = \"/t\"\n";
  EXPECT_EQ(error("[hub]\n"), "hub.toml: [hub] database: the PostgreSQL connection string is "
                              "required (\"host=/run/postgresql dbname=armcap_hub\")");
  EXPECT_EQ(error("[hub]\ndatabase = \"x\"\npull_intervals = 3\n"), "hub.toml: [hub] pull_intervals: unknown key");
  EXPECT_EQ(error("[hub]\ndatabase = \"x\"\n[kiosk]\n"), "hub.toml: [kiosk]: unknown table");
  EXPECT_EQ(error("[hub]\ndatabase = \"x\"\npage_size = 0\n"),
            "hub.toml: [hub] page_size: expected a value in [1, 1000], got 0");
  EXPECT_EQ(error("[hub]\ndatabase = \"x\"\n" + kiosk + "url = \"https://h:1\"\n"),
            "hub.toml: [kiosks 1] fingerprint: an https kiosk needs its certificate's SHA-256 "
            "fingerprint (armcapd --fingerprint prints it; openssl x509 -noout -fingerprint -sha256 -in CERT)");
  EXPECT_NE(error("[hub]\ndatabase = \"x\"\n" + kiosk + "url = \"https://h:1\"\nfingerprint = \"AB:CD\"\n")
                .find("[kiosks 1] fingerprint: expected the certificate's SHA-256"),
            std::string::npos);
  EXPECT_EQ(error("[hub]\ndatabase = \"x\"\n" + kiosk + "url = \"ftp://h:1\"\n"),
            "hub.toml: [kiosks 1] url: expected http://HOST:PORT or https://HOST:PORT, got \"ftp://h:1\"");
  EXPECT_EQ(error("[hub]\ndatabase = \"x\"\n" + kiosk + "url = \"http://h:1/api\"\n"),
            "hub.toml: [kiosks 1] url: a kiosk URL has no path, got \"http://h:1/api\"");
  EXPECT_EQ(error("[hub]\ndatabase = \"x\"\n" + kiosk + "url = \"http://h:1\"\n" + kiosk +
                  "url = \"http://h:2\"\n"),
            "hub.toml: [kiosks 2] name: \"a\" is listed twice");
  EXPECT_EQ(error("[hub]\ndatabase = \"x\"\n[[kiosks]]\nname = \"a b\"\n"),
            "hub.toml: [kiosks 1] name: expected 1-64 letters, digits, '-' or '_', got \"a b\"");
  EXPECT_EQ(error("[hub]\ndatabase = \"x\n"), "hub.toml:2: Error while parsing string: unescaped control characters other than TAB (U+0009) are explicitly prohibited");
}
