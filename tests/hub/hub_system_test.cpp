// armcap-hub against a real PostgreSQL 15 server (fixture hub_postgres) and real armcapd
// kiosks on loopback with the simulated camera and button: what the hub stores is compared
// row by row, bit for bit, with each kiosk's own SQLite file, read by the kiosk's Storage.
#include "hub_harness.h"

#include <armcap/daemon/storage.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

using namespace armcap::test;
using armcap::daemon::SessionInfo;
using armcap::daemon::Storage;
using Rows = std::vector<std::vector<std::optional<std::string>>>;

namespace {

std::string quotedSql(const std::string& s) { return "'" + s + "'"; }

// Every session of the kiosk is in the hub exactly once under its uid, for this kiosk, with
// the same samples, angles, joint summary and movement measures; how many were compared.
// Sessions still recording or processing are held by metadata only.
size_t expectHubHoldsKiosk(const std::string& db, Kiosk& kiosk) {
  Storage storage(kiosk.databasePath());
  const std::vector<SessionInfo> sessions = storage.sessions(0, 1000);
  const std::string held = queryValue(
      db, "SELECT count(*) FROM sessions WHERE kiosk = " + quotedSql(kiosk.name()));
  EXPECT_EQ(held, std::to_string(sessions.size())) << kiosk.name();
  for (const SessionInfo& s : sessions) {
    const std::string uid = quotedSql(s.uid);
    const Rows meta = queryRows(db, "SELECT kiosk, kiosk_session_id, state, sample_count, duration_s,"
                                    " change_number FROM sessions WHERE uid = " + uid);
    EXPECT_EQ(meta.size(), 1u) << s.uid;
    if (meta.size() != 1) continue;
    EXPECT_EQ(*meta[0][0], kiosk.name());
    EXPECT_EQ(*meta[0][1], std::to_string(s.id));
    EXPECT_EQ(*meta[0][2], armcap::daemon::sessionStateName(s.state));
    EXPECT_EQ(*meta[0][3], std::to_string(s.sampleCount));
    EXPECT_TRUE(sameReal(pgReal(meta[0][4]), s.duration_s));
    EXPECT_EQ(*meta[0][5], std::to_string(s.changeNumber));

    const auto samples = storage.samples(s.id);
    const Rows pgSamples = queryRows(
        db, "SELECT frame, device_time_s, host_time_s, shoulder_u_px, shoulder_x_m, elbow_y_m,"
            " hand_z_m, hand_state, truth_elbow_flexion_deg FROM samples WHERE session_uid = " +
                uid + " ORDER BY frame");
    EXPECT_EQ(pgSamples.size(), samples.size()) << s.uid;
    for (size_t i = 0; i < std::min(pgSamples.size(), samples.size()); ++i) {
      const auto& r = samples[i];
      const auto& p = pgSamples[i];
      EXPECT_EQ(*p[0], std::to_string(r.frameNumber));
      EXPECT_TRUE(sameReal(pgReal(p[1]), r.deviceTime_s)) << i;
      EXPECT_TRUE(sameReal(pgReal(p[2]), r.hostTime_s)) << i;
      EXPECT_TRUE(sameReal(pgReal(p[3]), r.markers[0].u_px)) << i;
      EXPECT_TRUE(sameReal(pgReal(p[4]), r.markers[0].position_m.x)) << i;
      EXPECT_TRUE(sameReal(pgReal(p[5]), r.markers[1].position_m.y)) << i;
      EXPECT_TRUE(sameReal(pgReal(p[6]), r.markers[2].position_m.z)) << i;
      EXPECT_EQ(*p[7], std::to_string(r.markers[2].state));
      EXPECT_TRUE(sameReal(pgReal(p[8]), r.truthDeg ? (*r.truthDeg)[3] : std::nan(""))) << i;
    }

    const auto angles = storage.angles(s.id);
    const Rows pgAngles = queryRows(
        db, "SELECT time_s, shoulder_flexion_deg, shoulder_abduction_deg, shoulder_rotation_deg,"
            " elbow_flexion_deg FROM angles WHERE session_uid = " + uid + " ORDER BY sample");
    EXPECT_EQ(pgAngles.size(), angles.size()) << s.uid;
    size_t differing = 0;
    for (size_t i = 0; i < std::min(pgAngles.size(), angles.size()); ++i) {
      differing += !sameReal(pgReal(pgAngles[i][0]), angles[i].time_s);
      for (int j = 0; j < 4; ++j)
        differing += !sameReal(pgReal(pgAngles[i][1 + j]), angles[i].anglesDeg[j]);
    }
    EXPECT_EQ(differing, 0u) << s.uid << ": angle values differ from the kiosk's";
    if (s.state == armcap::daemon::SessionState::Done) {
      EXPECT_GT(angles.size(), 20u);
    }

    for (const auto& joint : storage.jointSummary(s.id)) {
      const Rows j = queryRows(db, "SELECT min_deg, max_deg, range_deg, peak_velocity_deg_s FROM"
                                   " joint_summary WHERE session_uid = " + uid +
                                   " AND joint = " + quotedSql(joint.joint));
      EXPECT_EQ(j.size(), 1u) << joint.joint;
      if (j.size() != 1) continue;
      EXPECT_TRUE(sameReal(pgReal(j[0][0]), joint.min_deg));
      EXPECT_TRUE(sameReal(pgReal(j[0][2]), joint.range_deg));
      EXPECT_TRUE(sameReal(pgReal(j[0][3]), joint.peakVelocity_degps));
    }

    const auto metrics = storage.sessionMetrics(s.id);
    EXPECT_EQ(queryValue(db, "SELECT count(*) FROM session_metrics WHERE session_uid = " + uid),
              metrics ? "1" : "0");
    if (!metrics) continue;
    for (const auto& m : metrics->measures) {
      const Rows v = queryRows(db, "SELECT median, smallest_real_difference, movements FROM"
                                   " session_measures WHERE session_uid = " + uid +
                                   " AND measure = " + quotedSql(m.measure));
      EXPECT_EQ(v.size(), 1u) << m.measure;
      if (v.size() != 1) continue;
      EXPECT_TRUE(sameReal(pgReal(v[0][0]), m.median)) << m.measure;
      EXPECT_TRUE(sameReal(pgReal(v[0][1]), m.smallestRealDifference)) << m.measure;
      EXPECT_EQ(*v[0][2], std::to_string(m.movements));
    }
    size_t measureCount = 0;
    for (const auto& mv : metrics->movementRows)
      for (const auto& [name, value] : mv.measures) {
        ++measureCount;
        const Rows v = queryRows(db, "SELECT value FROM movement_measures WHERE session_uid = " +
                                         uid + " AND movement = " + std::to_string(mv.index) +
                                         " AND measure = " + quotedSql(name));
        EXPECT_EQ(v.size(), 1u) << name;
        if (v.size() != 1) continue;
        EXPECT_TRUE(sameReal(pgReal(v[0][0]), value)) << name << " movement " << mv.index;
      }
    EXPECT_EQ(queryValue(db, "SELECT count(*) FROM movement_measures WHERE session_uid = " + uid),
              std::to_string(measureCount));
  }
  return sessions.size();
}

// Records `count` sessions of 1.5 s (and 10 samples at least) on the kiosk one after the
// other and waits until all are processed.
void recordOneAfterAnother(Kiosk& k, int count) {
  for (int i = 0; i < count; ++i) {
    if (i > 0) sleepFor(1.2);  // the simulated subject back at rest
    ASSERT_GT(k.recordSession(1.5), 0) << k.daemon().log();
  }
  ASSERT_TRUE(k.waitAllDone()) << k.daemon().log();
}

}  // namespace

// Three kiosks, one session each: after one pull every session is in the hub once with the
// kiosk's own rows (its samples fetched in pages of 7); a second pull stores nothing and changes nothing; a session processed
// again on its kiosk is stored again in place.
TEST(HubSystem, EverySessionOfThreeKiosksAppearsOnceWithTheKiosksOwnNumbers) {
  ARMCAP_REQUIRE_TEST_POSTGRES(server);
  const std::string db = freshDatabase(server, "hub_three_kiosks");
  Kiosk a("a"), b("b"), c("c");
  ASSERT_TRUE(Kiosk::startAll({&a, &b, &c})) << a.daemon().log() << b.daemon().log() << c.daemon().log();
  recordOnEach({&a, &b, &c}, 1.5);

  HubProcess hub(db);
  hub.hubSettings += "samples_page_size = 7\n";  // each session's samples in several pages
  hub.writeConfig({&a, &b, &c});
  std::string out, err;
  ASSERT_EQ(hub.once(out, err), 0) << out << err;
  EXPECT_NE(out.find("kiosk a: ok, 1 sessions stored, cursor 0 -> "), std::string::npos) << out;
  EXPECT_NE(out.find("kiosk b: ok, 1 sessions stored"), std::string::npos) << out;
  EXPECT_NE(out.find("kiosk c: ok, 1 sessions stored"), std::string::npos) << out;
  EXPECT_EQ(queryValue(db, "SELECT count(*) FROM sessions"), "3");
  EXPECT_EQ(queryValue(db, "SELECT count(DISTINCT uid) FROM sessions"), "3");
  EXPECT_EQ(expectHubHoldsKiosk(db, a), 1u);
  EXPECT_EQ(expectHubHoldsKiosk(db, b), 1u);
  EXPECT_EQ(expectHubHoldsKiosk(db, c), 1u);
  // The patient label and the movement metrics are there to read.
  EXPECT_EQ(queryValue(db, "SELECT patient FROM kiosks WHERE name = 'b'"), "Patient b");
  EXPECT_GT(std::stoi(queryValue(db, "SELECT count(*) FROM session_measures")), 0);

  // Again: nothing new, the same rows.
  const std::string before =
      queryValue(db, "SELECT sum(hashtext(s::text)) FROM (SELECT * FROM angles ORDER BY 1, 2) s");
  ASSERT_EQ(hub.once(out, err), 0) << out << err;
  EXPECT_NE(out.find("kiosk a: ok, 0 sessions stored"), std::string::npos) << out;
  EXPECT_EQ(queryValue(db, "SELECT count(*) FROM sessions"), "3");
  EXPECT_EQ(queryValue(db, "SELECT sum(hashtext(s::text)) FROM (SELECT * FROM angles ORDER BY 1, 2) s"),
            before);
  // The record of each pull: two per kiosk, both ok, the first storing what there was.
  EXPECT_EQ(queryValue(db, "SELECT count(*) FROM pulls WHERE outcome = 'ok'"), "6");
  EXPECT_EQ(queryValue(db, "SELECT string_agg(sessions_stored::text, ',' ORDER BY id) FROM pulls"
                           " WHERE kiosk = 'a'"),
            "1,0");
  // A session processed again on its kiosk comes back once, replaced, not added.
  ASSERT_EQ(a.daemon().client()->Post("/api/v1/sessions/1/process", "", "application/json")->status, 202);
  for (int i = 0; i < 400; ++i, sleepFor(0.25)) {
    Storage storage(a.databasePath());
    if (storage.session(1)->changeNumber > std::stoll(queryValue(db, "SELECT cursor FROM kiosks WHERE name = 'a'")) &&
        storage.session(1)->state == armcap::daemon::SessionState::Done)
      break;
  }
  ASSERT_EQ(hub.once(out, err, {"--kiosk", "a"}), 0) << out << err;
  EXPECT_NE(out.find("kiosk a: ok, 1 sessions stored"), std::string::npos) << out;
  EXPECT_EQ(out.find("kiosk b"), std::string::npos) << out;
  EXPECT_EQ(expectHubHoldsKiosk(db, a), 1u);
  EXPECT_EQ(queryValue(db, "SELECT count(*) FROM sessions"), "3");
}

// kill -9 of the hub in the middle of a pull: the kiosk is stopped (SIGSTOP) right after the
// hub stored its first session, so the hub is waiting on the kiosk, mid-pull, when it dies.
// Restarted, it closes the dead pull's record, resumes from the cursor the last committed
// session left and stores the rest: every session once.
TEST(HubSystem, KillNineMidPullLosesAndDuplicatesNothingAndTheCursorResumes) {
  ARMCAP_REQUIRE_TEST_POSTGRES(server);
  const std::string db = freshDatabase(server, "hub_kill_nine");
  Kiosk k("k");
  ASSERT_TRUE(k.start()) << k.daemon().log();
  ASSERT_NO_FATAL_FAILURE(recordOneAfterAnother(k, 3));

  HubProcess hub(db);
  hub.hubSettings = "pull_interval_s = 60\nrequest_timeout_s = 30\npage_size = 1\n";
  hub.writeConfig({&k});
  ASSERT_TRUE(hub.start());
  ASSERT_TRUE(hub.waitForLog("hub: k: stored session", 30)) << hub.log();
  ::kill(k.daemon().pid(), SIGSTOP);
  sleepFor(0.3);  // the hub's next request now waits on the stopped kiosk
  const std::string storedBeforeKill = queryValue(db, "SELECT count(*) FROM sessions");
  EXPECT_EQ(queryValue(db, "SELECT outcome FROM pulls ORDER BY id DESC LIMIT 1"), "running");
  hub.kill9();
  ::kill(k.daemon().pid(), SIGCONT);
  const int stored = std::stoi(storedBeforeKill);
  EXPECT_GE(stored, 1);
  EXPECT_LT(stored, 3) << "the hub was not killed mid-pull";
  // The cursor is the change number of the last committed session: nothing half-stored.
  const std::string cursor = queryValue(db, "SELECT cursor FROM kiosks WHERE name = 'k'");
  EXPECT_EQ(cursor, queryValue(db, "SELECT max(change_number) FROM sessions"));
  EXPECT_EQ(queryValue(db, "SELECT count(*) FROM samples s WHERE NOT EXISTS (SELECT 1 FROM"
                           " sessions WHERE uid = s.session_uid)"), "0");

  std::string out, err;
  ASSERT_EQ(hub.once(out, err), 0) << out << err;
  EXPECT_NE(out.find("kiosk k: ok, " + std::to_string(3 - stored) + " sessions stored, cursor " +
                     cursor + " -> "),
            std::string::npos)
      << out;
  EXPECT_EQ(expectHubHoldsKiosk(db, k), 3u);
  EXPECT_EQ(queryValue(db, "SELECT count(*) FROM sessions"), "3");
  const Rows pulls = queryRows(db, "SELECT outcome, cursor_before, sessions_stored, error FROM pulls ORDER BY id");
  ASSERT_EQ(pulls.size(), 2u);
  EXPECT_EQ(*pulls[0][0], "interrupted");
  EXPECT_EQ(*pulls[0][2], storedBeforeKill);
  EXPECT_EQ(*pulls[1][0], "ok");
  EXPECT_EQ(*pulls[1][1], cursor);
}

// A PostgreSQL server of the test's own (the shared fixture's would cut the other tests'
// connections): test_postgres.sh start, restart (as by a crash) and stop.
class OwnPostgres {
 public:
  OwnPostgres() : dir_(std::filesystem::temp_directory_path() /
                       ("armcap-own-pg-" + std::to_string(::getpid()))) {
    started_ = run("start");
    std::ifstream in(dir_ / "connection");
    std::getline(in, server_.connection);
  }
  ~OwnPostgres() {
    run("stop");
    std::filesystem::remove_all(dir_);
  }
  bool started() const { return started_ && !server_.connection.empty(); }
  const TestPostgres& server() const { return server_; }
  bool restart() { return run("restart"); }

 private:
  bool run(const std::string& action) {
    const std::string command = "sh " + std::string(ARMCAP_TEST_DATA_DIR) +
                                "/../hub/test_postgres.sh " + action + " " + dir_.string() +
                                " >" + (dir_.string() + ".log") + " 2>&1";
    return std::system(command.c_str()) == 0;
  }
  std::filesystem::path dir_;
  TestPostgres server_;
  bool started_ = false;
};

// PostgreSQL crashes and comes back in the middle of a pull: the session being stored is
// either whole or absent, the hub reconnects by itself, marks the cut pull interrupted, and
// the next pull resumes from the cursor: every session once, as the kiosk holds it.
TEST(HubSystem, PostgresRestartMidPullLosesAndDuplicatesNothingAndTheHubReconnects) {
  ARMCAP_REQUIRE_TEST_POSTGRES(shared);  // the binaries are there (else skipped)
  OwnPostgres own;
  ASSERT_TRUE(own.started()) << "a server of the test's own did not start";
  const std::string db = freshDatabase(own.server(), "hub_pg_restart");
  Kiosk k("k");
  ASSERT_TRUE(k.start()) << k.daemon().log();
  ASSERT_NO_FATAL_FAILURE(recordOneAfterAnother(k, 3));

  HubProcess hub(db);
  hub.hubSettings = "pull_interval_s = 0.2\nbackoff_initial_s = 0.2\nbackoff_max_s = 0.4\n"
                    "request_timeout_s = 30\npage_size = 1\n";
  hub.writeConfig({&k});
  ASSERT_TRUE(hub.start());
  ASSERT_TRUE(hub.waitForLog("hub: k: stored session", 30)) << hub.log();
  ::kill(k.daemon().pid(), SIGSTOP);  // the pull now waits on the kiosk, mid-way
  sleepFor(0.3);
  const int storedBefore = std::stoi(queryValue(db, "SELECT count(*) FROM sessions"));
  ASSERT_TRUE(own.restart());
  ::kill(k.daemon().pid(), SIGCONT);
  EXPECT_GE(storedBefore, 1);
  EXPECT_LT(storedBefore, 3) << "the server was not restarted mid-pull";

  bool caughtUp = false;
  for (int i = 0; i < 200 && !caughtUp; ++i, sleepFor(0.1))
    caughtUp = queryValue(db, "SELECT count(*) FROM sessions") == "3" &&
               queryValue(db, "SELECT count(*) FROM pulls WHERE outcome = 'running'") == "0";
  ASSERT_TRUE(caughtUp) << hub.log();
  EXPECT_TRUE(hub.waitForLog("hub database: ", 1)) << "the lost connection was not logged\n" << hub.log();
  EXPECT_EQ(hub.terminate(), 0) << hub.log();
  EXPECT_EQ(expectHubHoldsKiosk(db, k), 3u);
  EXPECT_EQ(queryValue(db, "SELECT cursor FROM kiosks WHERE name = 'k'"),
            queryValue(db, "SELECT max(change_number) FROM sessions"));
  const Rows pulls = queryRows(db, "SELECT outcome, sessions_stored FROM pulls ORDER BY id");
  ASSERT_GE(pulls.size(), 2u);
  EXPECT_EQ(*pulls[0][0], "interrupted");  // its connection died with the server
  EXPECT_EQ(*pulls[0][1], std::to_string(storedBefore));
  int storedAfter = 0;
  for (size_t i = 1; i < pulls.size(); ++i) {
    EXPECT_EQ(*pulls[i][0], "ok") << i;
    storedAfter += std::stoi(*pulls[i][1]);
  }
  EXPECT_EQ(storedBefore + storedAfter, 3) << "a session was stored twice or not at all";
}

// A kiosk reinstalled with a new database numbers its changes from 1 again: the hub sees
// another database_id in the feed, starts that kiosk's cursor over and stores the new
// sessions beside the old ones; with the old cursor they would all have been skipped.
TEST(HubSystem, AReinstalledKioskIsPulledFromTheStartOfItsNewDatabase) {
  ARMCAP_REQUIRE_TEST_POSTGRES(server);
  const std::string db = freshDatabase(server, "hub_reinstalled");
  Kiosk k("k");
  ASSERT_TRUE(k.start()) << k.daemon().log();
  ASSERT_NO_FATAL_FAILURE(recordOneAfterAnother(k, 2));
  HubProcess hub(db);
  hub.writeConfig({&k});
  std::string out, err;
  ASSERT_EQ(hub.once(out, err), 0) << out << err;
  const std::string firstId = queryValue(db, "SELECT database_id FROM kiosks WHERE name = 'k'");
  EXPECT_EQ(firstId, Storage(k.databasePath()).databaseId());
  const int64_t oldCursor = std::stoll(queryValue(db, "SELECT cursor FROM kiosks WHERE name = 'k'"));
  EXPECT_GE(oldCursor, 4);  // two sessions, each changed at least twice

  k.stop();
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(k.databasePath() + suffix);
  ASSERT_TRUE(k.start()) << k.daemon().log();
  ASSERT_NO_FATAL_FAILURE(recordOneAfterAnother(k, 1));
  const std::string secondId = Storage(k.databasePath()).databaseId();
  EXPECT_NE(secondId, firstId);
  ASSERT_EQ(hub.once(out, err), 0) << out << err;
  EXPECT_NE(out.find("kiosk k: ok, 1 sessions stored, cursor " + std::to_string(oldCursor) + " -> "),
            std::string::npos) << out;
  EXPECT_NE(err.find("answers from another database"), std::string::npos) << err;
  EXPECT_EQ(queryValue(db, "SELECT count(*) FROM sessions WHERE kiosk = 'k'"), "3");
  EXPECT_EQ(queryValue(db, "SELECT database_id FROM kiosks WHERE name = 'k'"), secondId);
  const int64_t newCursor = std::stoll(queryValue(db, "SELECT cursor FROM kiosks WHERE name = 'k'"));
  EXPECT_LT(newCursor, oldCursor);  // counts in the new database now
  EXPECT_EQ(newCursor, Storage(k.databasePath()).sessions(0, 10).front().changeNumber);
  // Both kiosk ids 1 (one per database), each session once under its own uid.
  EXPECT_EQ(queryValue(db, "SELECT count(*) FROM sessions WHERE kiosk_session_id = 1"), "2");
  ASSERT_EQ(hub.once(out, err), 0) << out << err;
  EXPECT_NE(out.find("kiosk k: ok, 0 sessions stored"), std::string::npos) << out;
}

// A kiosk that is away: each failed pull is recorded with its error and the next attempt
// waits twice as long (0.2, 0.4, 0.8 s, capped at 0.8 s), the other kiosk is pulled
// meanwhile; back on the same port with a session more, it catches up on its own schedule and
// its failures reset.
TEST(HubSystem, OfflineKioskBacksOffExponentiallyThenCatchesUp) {
  ARMCAP_REQUIRE_TEST_POSTGRES(server);
  const std::string db = freshDatabase(server, "hub_offline");
  Kiosk up("up"), away("away");
  ASSERT_TRUE(Kiosk::startAll({&up, &away})) << up.daemon().log() << away.daemon().log();
  recordOnEach({&up, &away}, 1.5);
  away.stop();

  HubProcess hub(db);
  hub.hubSettings =
      "pull_interval_s = 0.1\nbackoff_initial_s = 0.2\nbackoff_max_s = 0.8\nrequest_timeout_s = 30\n";
  hub.writeConfig({&up, &away});
  ASSERT_TRUE(hub.start());
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(hub.waitForLog("hub: away: pull failed", 20)) << hub.log();
  const Rows failed = queryRows(
      db, "SELECT extract(epoch FROM started_at), error FROM pulls WHERE kiosk = 'away' ORDER BY id");
  ASSERT_GE(failed.size(), 5u);
  const double expected[] = {0.2, 0.4, 0.8, 0.8};
  for (size_t i = 0; i < 4; ++i) {
    const double gap = pgReal(failed[i + 1][0]) - pgReal(failed[i][0]);
    EXPECT_GE(gap, expected[i] - 0.02) << "attempt " << i + 2;
    EXPECT_LT(gap, expected[i] + 0.3) << "attempt " << i + 2;
  }
  EXPECT_NE(failed[0][1]->find("GET /api/v1/sessions?changed_after=0"), std::string::npos) << *failed[0][1];
  EXPECT_GE(std::stoi(queryValue(db, "SELECT failures FROM kiosks WHERE name = 'away'")), 5);
  EXPECT_EQ(queryValue(db, "SELECT count(*) FROM sessions WHERE kiosk = 'up'"), "1");
  EXPECT_EQ(queryValue(db, "SELECT count(*) FROM pulls WHERE kiosk = 'up' AND outcome <> 'ok'"), "0")
      << queryValue(db, "SELECT string_agg(error, '; ') FROM pulls WHERE kiosk = 'up'");
  // Prometheus sees it: the kiosk down, its errors counted, the other one up.
  std::string metrics = hub.metrics();
  EXPECT_NE(metrics.find("armcap_hub_database_up 1\n"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("armcap_hub_kiosk_up{kiosk=\"away\"} 0\n"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("armcap_hub_kiosk_up{kiosk=\"up\"} 1\n"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("armcap_hub_sessions{kiosk=\"up\"} 1\n"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("armcap_hub_last_good_pull_age_seconds{kiosk=\"away\"} +Inf\n"),
            std::string::npos) << metrics;
  const size_t errors = metrics.find("armcap_hub_pull_errors_total{kiosk=\"away\"} ");
  ASSERT_NE(errors, std::string::npos) << metrics;
  EXPECT_GE(std::atoi(metrics.c_str() + errors + 43), 5) << metrics;

  // Back, with a session more: the hub catches up on its own schedule.
  ASSERT_TRUE(away.start()) << away.daemon().log();
  recordOnEach({&away}, 1.5);
  bool caughtUp = false;
  for (int i = 0; i < 100 && !caughtUp; ++i, sleepFor(0.1))
    caughtUp = queryValue(db, "SELECT count(*) FROM sessions WHERE kiosk = 'away' AND state = 'done'") == "2" &&
               queryValue(db, "SELECT failures FROM kiosks WHERE name = 'away'") == "0";
  ASSERT_TRUE(caughtUp) << hub.log();
  metrics = hub.metrics();
  EXPECT_NE(metrics.find("armcap_hub_kiosk_up{kiosk=\"away\"} 1\n"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("armcap_hub_sessions{kiosk=\"away\"} 2\n"), std::string::npos) << metrics;
  EXPECT_EQ(hub.terminate(), 0);
  EXPECT_EQ(expectHubHoldsKiosk(db, away), 2u);
  EXPECT_EQ(expectHubHoldsKiosk(db, up), 1u);
  EXPECT_EQ(queryValue(db, "SELECT last_error FROM kiosks WHERE name = 'away'"), "");
}

// HTTPS with the kiosk's self-signed certificate pinned by its SHA-256 (as openssl prints
// it): pulled; with any other fingerprint the handshake is refused, nothing is stored and
// the error names the pin.
TEST(HubSystem, HttpsKioskIsPulledOnlyWithItsPinnedCertificate) {
  ARMCAP_REQUIRE_TEST_POSTGRES(server);
  if (std::system("command -v openssl >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "openssl is missing: cannot make a certificate (deploy/bootstrap.sh installs it)";
  const std::string db = freshDatabase(server, "hub_tls");
  Kiosk k("tls");
  const std::string cert = (k.daemon().dir() / "cert.pem").string();
  const std::string key = (k.daemon().dir() / "key.pem").string();
  ASSERT_TRUE(makeSelfSignedCertificate(cert, key));
  k.daemon().tlsCert = cert;
  k.daemon().tlsKey = key;
  ASSERT_TRUE(k.start()) << k.daemon().log();
  recordOnEach({&k}, 1.5);
  const std::string fingerprintFile = (k.daemon().dir() / "fingerprint").string();
  ASSERT_EQ(std::system(("openssl x509 -noout -fingerprint -sha256 -in " + cert + " > " +
                         fingerprintFile).c_str()), 0);
  std::string fingerprint = readText(fingerprintFile);
  while (!fingerprint.empty() && fingerprint.back() == '\n') fingerprint.pop_back();

  HubProcess hub(db);
  std::string wrong = fingerprint;
  wrong.back() = wrong.back() == '0' ? '1' : '0';
  hub.extraKioskLines = "fingerprint = \"" + wrong + "\"\n";
  hub.writeConfig({&k});
  std::string out, err;
  EXPECT_EQ(hub.once(out, err), 1) << out << err;
  EXPECT_NE(out.find("kiosk tls: failed, 0 sessions stored"), std::string::npos) << out;
  EXPECT_NE(out.find("is the kiosk's certificate the pinned"), std::string::npos) << out;
  EXPECT_EQ(queryValue(db, "SELECT count(*) FROM sessions"), "0");

  hub.extraKioskLines = "fingerprint = \"" + fingerprint + "\"\n";
  hub.writeConfig({&k});
  ASSERT_EQ(hub.once(out, err), 0) << out << err;
  EXPECT_EQ(expectHubHoldsKiosk(db, k), 1u);
}

namespace {

// A shell command's standard output, its last line break dropped.
std::string commandOutput(const std::string& command) {
  std::string out;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return out;
  char buffer[512];
  while (std::fgets(buffer, sizeof buffer, pipe)) out += buffer;
  ::pclose(pipe);
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}

}  // namespace

// [api] tls = "self-signed": armcapd makes its key and certificate at its first start and logs
// the fingerprint; `armcapd --fingerprint` prints the same one, which is the SHA-256 of the
// certificate openssl receives on the wire; the hub pulls the kiosk pinned to what armcapd
// printed. After a restart the kiosk serves the same certificate and the same pin pulls on.
TEST(HubSystem, SelfSignedKioskIsPulledWithTheFingerprintItPrints) {
  ARMCAP_REQUIRE_TEST_POSTGRES(server);
  const std::string db = freshDatabase(server, "hub_self_signed");
  Kiosk k("selfsigned");
  k.daemon().tlsSelfSigned = true;
  ASSERT_TRUE(k.start()) << k.daemon().log();
  const std::string fingerprintCommand = kArmcapdPath + " --config " +
                                         (k.daemon().dir() / "armcapd.toml").string() +
                                         " --fingerprint 2>&1";
  const std::string printed = commandOutput(fingerprintCommand);
  ASSERT_EQ(printed.rfind("SHA256:", 0), 0u) << printed;
  ASSERT_EQ(printed.size(), 7u + 32 * 3 - 1) << printed;
  const std::string certificate = k.daemon().certificate();
  EXPECT_NE(k.daemon().log().find("api: TLS certificate " + certificate + " (made now), fingerprint " +
                                  printed),
            std::string::npos)
      << k.daemon().log();
  if (std::system("command -v openssl >/dev/null 2>&1") == 0) {
    const std::string served = commandOutput(
        "openssl s_client -connect 127.0.0.1:" + std::to_string(k.daemon().port()) +
        " </dev/null 2>/dev/null | openssl x509 -noout -fingerprint -sha256");
    EXPECT_EQ(served, "sha256 Fingerprint=" + printed.substr(7));
  }
  recordOnEach({&k}, 1.5);

  HubProcess hub(db);
  hub.extraKioskLines = "fingerprint = \"" + printed + "\"\n";
  hub.writeConfig({&k});
  std::string out, err;
  ASSERT_EQ(hub.once(out, err), 0) << out << err;
  EXPECT_EQ(expectHubHoldsKiosk(db, k), 1u);

  k.stop();
  ASSERT_TRUE(k.start()) << k.daemon().log();
  EXPECT_NE(k.daemon().log().find("api: TLS certificate " + certificate + ", fingerprint " + printed),
            std::string::npos)
      << k.daemon().log();
  EXPECT_EQ(commandOutput(fingerprintCommand), printed);
  recordOnEach({&k}, 1.5);
  ASSERT_EQ(hub.once(out, err), 0) << out << err;
  EXPECT_EQ(expectHubHoldsKiosk(db, k), 2u);
}

namespace {

// Waits until the kiosk's log holds `part` at least `count` times; false after timeout_s.
bool waitForKioskLog(Kiosk& k, const std::string& part, int count, double timeout_s = 60) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    const std::string log = k.daemon().log();
    int seen = 0;
    for (size_t at = log.find(part); at != std::string::npos; at = log.find(part, at + 1)) ++seen;
    if (seen >= count) return true;
    if (std::chrono::steady_clock::now() > deadline) return false;
    sleepFor(0.05);
  }
}

// What the hub holds of a session, as one line: its samples' and angles' counts and exact
// sums (PostgreSQL prints doubles with their shortest exact digits), and the md5 of its
// report and measures.
std::string hubDigest(const std::string& db, const std::string& uid) {
  const std::string where = " WHERE session_uid = " + quotedSql(uid);
  return queryValue(db, "SELECT count(*) || ' ' || coalesce(sum(frame), 0) || ' ' ||"
                        " coalesce(sum(device_time_s), 0) || ' ' || coalesce(sum(hand_z_m), 0) ||"
                        " ' ' || coalesce(sum(shoulder_u_px), 0) FROM samples" + where) +
         " | " + queryValue(db, "SELECT count(*) || ' ' || coalesce(sum(elbow_flexion_deg), 0) FROM angles" + where) +
         " | " + queryValue(db, "SELECT md5(coalesce(report::text, '')) FROM sessions WHERE uid = " + quotedSql(uid)) +
         " | " + queryValue(db, "SELECT md5(coalesce(string_agg(measure || '=' || coalesce(median::text, 'null'), ','"
                                " ORDER BY measure), '')) FROM session_measures" + where);
}

}  // namespace

// Retention with the hub: the hub acknowledges each session it has committed; the kiosk keeps
// what is acknowledged but young ([storage] retention_days = 1) and what is old but not
// acknowledged, and removes the samples and files of what is both (restarted with
// retention_days of 0.086 s), keeping the session, its angles and measures and its change
// number. The hub's later pulls store nothing again and lose nothing, also from cursor 0.
TEST(HubSystem, KioskRemovesOnlyOldSessionsTheHubAcknowledged) {
  ARMCAP_REQUIRE_TEST_POSTGRES(server);
  const std::string db = freshDatabase(server, "hub_retention");
  Kiosk k("retention");
  k.daemon().storageLines = "retention_days = 1\n";
  ASSERT_TRUE(k.start()) << k.daemon().log();
  recordOneAfterAnother(k, 2);

  HubProcess hub(db);
  hub.writeConfig({&k});
  std::string out, err;
  ASSERT_EQ(hub.once(out, err), 0) << out << err;
  EXPECT_NE(out.find("kiosk retention: ok, 2 sessions stored"), std::string::npos) << out;
  EXPECT_EQ(expectHubHoldsKiosk(db, k), 2u);
  // Acknowledged, younger than a day: kept.
  ASSERT_TRUE(waitForKioskLog(k, "retention: 0 sessions removed; 2 the hub holds are younger than 1 days", 1))
      << k.daemon().log();
  std::vector<SessionInfo> before;
  {
    Storage kiosk(k.databasePath());
    before = kiosk.sessions(0, 100);
    ASSERT_EQ(before.size(), 2u);
    for (const SessionInfo& s : before) {
      EXPECT_FALSE(s.samplesRemoved);
      EXPECT_EQ(static_cast<int64_t>(kiosk.samples(s.id).size()), s.sampleCount);
      EXPECT_GE(s.sampleCount, 10);  // what recordOneAfterAnother waits for
    }
  }
  std::map<std::string, std::string> digests;
  for (const SessionInfo& s : before) digests[s.uid] = hubDigest(db, s.uid);

  // Older than 0.086 s: both go at the next start.
  k.stop();
  k.daemon().storageLines = "retention_days = 0.000001\n";
  ASSERT_TRUE(k.start()) << k.daemon().log();
  ASSERT_TRUE(waitForKioskLog(k, "retention: 2 sessions removed", 1)) << k.daemon().log();
  {
    Storage kiosk(k.databasePath());
    for (const SessionInfo& was : before) {
      const SessionInfo now = *kiosk.session(was.id);
      EXPECT_TRUE(now.samplesRemoved);
      EXPECT_EQ(now.sampleCount, was.sampleCount);
      EXPECT_EQ(now.changeNumber, was.changeNumber);
      EXPECT_EQ(now.state, armcap::daemon::SessionState::Done);
      EXPECT_TRUE(kiosk.samples(was.id).empty());
      EXPECT_FALSE(kiosk.resultFile(was.id, "markers.trc"));
      EXPECT_GT(kiosk.angles(was.id).size(), 20u);
      EXPECT_FALSE(kiosk.jointSummary(was.id).empty());
    }
  }
  const auto cli = k.daemon().client();
  const std::string first = std::to_string(before.back().id);
  auto res = cli->Get("/api/v1/sessions/" + first + "/samples");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 410) << res->body;
  res = cli->Get("/api/v1/sessions/" + first + "/markers.trc");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 410) << res->body;
  res = cli->Post("/api/v1/sessions/" + first + "/process", "", "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 409) << res->body;
  res = cli->Get("/api/v1/sessions/" + first);
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);

  // A third session, old at once but not acknowledged: a pass (asked for by a repeated
  // acknowledgement of the first) keeps it.
  recordOneAfterAnother(k, 1);
  const nlohmann::json again = {{"sessions", {{{"uid", before.back().uid}, {"samples", before.back().sampleCount}}}}};
  res = cli->Post("/api/v1/sessions/acknowledge", again.dump(), "application/json");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_EQ(nlohmann::json::parse(res->body)["acknowledged"].size(), 1u) << res->body;
  ASSERT_TRUE(waitForKioskLog(k, "retention: 0 sessions removed; 0 the hub holds", 1)) << k.daemon().log();
  std::string third;
  {
    Storage kiosk(k.databasePath());
    const std::vector<SessionInfo> all = kiosk.sessions(0, 100);
    ASSERT_EQ(all.size(), 3u);
    third = all.front().uid;
    EXPECT_FALSE(all.front().samplesRemoved);
    EXPECT_EQ(static_cast<int64_t>(kiosk.samples(all.front().id).size()), all.front().sampleCount);
  }

  // The hub pulls only the new one, acknowledges it, and the kiosk then removes its samples.
  ASSERT_EQ(hub.once(out, err), 0) << out << err;
  EXPECT_NE(out.find("kiosk retention: ok, 1 sessions stored"), std::string::npos) << out;
  digests[third] = hubDigest(db, third);
  EXPECT_NE(digests[third].rfind("0 ", 0), 0u) << digests[third];  // samples held
  EXPECT_EQ(digests[third].find("| 0 "), std::string::npos) << digests[third];  // angles held
  ASSERT_TRUE(waitForKioskLog(k, "retention: 1 sessions removed", 1)) << k.daemon().log();
  for (const auto& [uid, digest] : digests) EXPECT_EQ(hubDigest(db, uid), digest) << uid;

  // Later pulls: nothing to store; from cursor 0 every session is listed and stored again,
  // and the hub's samples stay as they were.
  ASSERT_EQ(hub.once(out, err), 0) << out << err;
  EXPECT_NE(out.find("kiosk retention: ok, 0 sessions stored"), std::string::npos) << out;
  queryValue(db, "UPDATE kiosks SET cursor = 0 WHERE name = 'retention'");
  ASSERT_EQ(hub.once(out, err), 0) << out << err;
  EXPECT_NE(out.find("kiosk retention: ok, 3 sessions stored"), std::string::npos) << out;
  EXPECT_EQ(queryValue(db, "SELECT count(*) FROM sessions"), "3");
  for (const auto& [uid, digest] : digests) EXPECT_EQ(hubDigest(db, uid), digest) << uid;
}
