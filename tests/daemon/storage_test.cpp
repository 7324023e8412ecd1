// Tests of the SQLite storage: migrations, sessions, samples, results, jobs, kill -9.
#include <armcap/daemon/sample_writer.h>
#include <armcap/daemon/storage.h>

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <regex>
#include <string>

using namespace armcap::daemon;
namespace fs = std::filesystem;

namespace {

// A fresh state directory per test, removed afterwards.
class StorageTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("armcap-storage-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string db() const { return (dir_ / "armcap.db").string(); }

  fs::path dir_;
};

SampleRow makeSample(int64_t frame) {
  SampleRow r;
  r.frameNumber = frame;
  r.deviceTime_s = 100.0 + frame / 30.0;
  r.hostTime_s = 5000.0 + frame / 30.0;
  for (int m = 0; m < kMarkerCount; ++m) {
    r.markers[m].u_px = 100.0 + m + frame;
    r.markers[m].v_px = 200.0 + m;
    r.markers[m].position_m = {0.1 * m, -0.2, 1.5};
    r.markers[m].state = 1 + (m % 2);
  }
  return r;
}

// A full disk without root or a small filesystem: SQLite's own page limit gives the same
// SQLITE_FULL ("database or disk is full") that a full disk gives. Storage has no way to set
// it (nor should it); SQLite's auto-extension hook, registered by the test process only,
// runs PRAGMA max_page_count on every connection opened while a limit is set.
std::atomic<int> gPageLimit{0};

int limitPages(sqlite3* db, const char**, const struct sqlite3_api_routines*) {
  const int limit = gPageLimit.load();
  if (limit <= 0) return SQLITE_OK;
  const std::string sql = "PRAGMA max_page_count = " + std::to_string(limit);
  return sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr);
}

// Connections opened while alive get at most `pages` pages; later ones none of this.
struct PageLimit {
  explicit PageLimit(int pages) {
    gPageLimit = pages;
    sqlite3_auto_extension(reinterpret_cast<void (*)()>(limitPages));
  }
  ~PageLimit() {
    sqlite3_cancel_auto_extension(reinterpret_cast<void (*)()>(limitPages));
    gPageLimit = 0;
  }
};

int pageCount(const std::string& path) {
  sqlite3* db = nullptr;
  int pages = -1;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* stmt = nullptr;
    if (sqlite3_prepare_v2(db, "PRAGMA page_count", -1, &stmt, nullptr) == SQLITE_OK &&
        sqlite3_step(stmt) == SQLITE_ROW)
      pages = sqlite3_column_int(stmt, 0);
    sqlite3_finalize(stmt);
  }
  sqlite3_close(db);
  return pages;
}

int64_t rowCount(const std::string& path, const std::string& table) {
  sqlite3* db = nullptr;
  int64_t rows = -1;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* stmt = nullptr;
    if (sqlite3_prepare_v2(db, ("SELECT count(*) FROM " + table).c_str(), -1, &stmt, nullptr) ==
            SQLITE_OK &&
        sqlite3_step(stmt) == SQLITE_ROW)
      rows = sqlite3_column_int64(stmt, 0);
    sqlite3_finalize(stmt);
  }
  sqlite3_close(db);
  return rows;
}

}  // namespace

TEST_F(StorageTest, NewDatabaseIsWalAtCurrentVersion) {
  Storage storage(db());
  EXPECT_EQ(storage.schemaVersion(), Storage::currentSchemaVersion());
  EXPECT_GE(Storage::currentSchemaVersion(), 2);
  EXPECT_EQ(storage.integrityCheck(), "ok");
  EXPECT_TRUE(fs::exists(db() + "-wal"));
}

TEST_F(StorageTest, MigratesAnOlderSchemaKeepingItsData) {
  // A version-1 file with one finished session, as the first release wrote it.
  Storage::createAtVersion(db(), 1,
                           "INSERT INTO sessions(id, state, started_at, started_unix, duration_s)"
                           " VALUES(7, 'done', '2026-01-01T00:00:00Z', 1767225600, 12.5);");
  Storage storage(db());
  EXPECT_EQ(storage.schemaVersion(), Storage::currentSchemaVersion());
  const auto info = storage.session(7);
  ASSERT_TRUE(info);
  EXPECT_EQ(info->state, SessionState::Done);
  EXPECT_DOUBLE_EQ(info->duration_s, 12.5);
  EXPECT_EQ(storage.sessions(1767225600, 10).size(), 1u);  // uses the version-2 index
  EXPECT_FALSE(info->bodyFromCamera);                      // the version-3 column
  EXPECT_EQ(info->mounting, "");                           // the version-5 column
  EXPECT_EQ(storage.integrityCheck(), "ok");
}

// A database as the schema before ids were AUTOINCREMENT wrote it (version 3), with rows in
// every table that refers to a session: the step that rebuilds sessions and jobs keeps every
// row and every id, gives each session a distinct UUID, and from then on a deleted id is
// never handed out again.
TEST_F(StorageTest, AutoincrementMigrationKeepsEveryRowAndIdsAreNeverReused) {
  Storage::createAtVersion(
      db(), 3,
      "INSERT INTO subjects(id, side, height_m, mass_kg, sex, created_at)"
      " VALUES(1, 'right', 1.7, 70, 'f', '2026-01-01T00:00:00Z');"
      "INSERT INTO sessions(id, subject_id, state, started_at, started_unix, duration_s,"
      " end_reason, camera, body_from_camera) VALUES"
      " (2, 1, 'done', '2026-01-01T00:00:00Z', 1767225600, 12.5, 'button', 'sim', ''),"
      " (5, NULL, 'queued', '2026-01-02T00:00:00Z', 1767312000, 3, 'api', 'sim',"
      "  '1 0 0 0 1 0 0 0 1');"
      "INSERT INTO samples(session_id, frame, device_time_s, host_time_s, m0_state, m1_state,"
      " m2_state) VALUES(2, 0, 1.0, 2.0, 1, 1, 1), (2, 1, 1.1, 2.1, 1, 0, 1), (5, 0, 3, 4, 2, 2, 2);"
      "INSERT INTO angles(session_id, sample, time_s, elbow_flexion_deg) VALUES(2, 0, 0, 42.5);"
      "INSERT INTO joint_summary VALUES(2, 'elbow_flexion', 10, 52.5, 42.5);"
      "INSERT INTO reports VALUES(2, '{\"frames\": 2}', '2026-01-01T01:00:00Z');"
      "INSERT INTO result_files VALUES(2, 'angles.csv', 'time_s\n');"
      "INSERT INTO jobs(id, session_id, state, tries, queued_at, updated_at) VALUES"
      " (3, 2, 'done', 1, 'a', 'b'), (9, 5, 'queued', 0, 'c', 'd');");
  int64_t newId = 0;
  {
    Storage storage(db());
    EXPECT_EQ(storage.schemaVersion(), Storage::currentSchemaVersion());
    EXPECT_EQ(storage.integrityCheck(), "ok");
    const auto two = storage.session(2);
    const auto five = storage.session(5);
    ASSERT_TRUE(two && five);
    EXPECT_EQ(two->subjectId, 1);
    EXPECT_EQ(two->state, SessionState::Done);
    EXPECT_DOUBLE_EQ(two->duration_s, 12.5);
    EXPECT_EQ(two->endReason, EndReason::Button);
    EXPECT_EQ(two->sampleCount, 2);
    EXPECT_EQ(five->sampleCount, 1);
    ASSERT_TRUE(five->bodyFromCamera);
    EXPECT_EQ((*five->bodyFromCamera)[4], 1.0);
    const std::regex uuid("[0-9a-f]{8}-[0-9a-f]{4}-4[0-9a-f]{3}-[89ab][0-9a-f]{3}-[0-9a-f]{12}");
    EXPECT_TRUE(std::regex_match(two->uid, uuid)) << two->uid;
    EXPECT_TRUE(std::regex_match(five->uid, uuid)) << five->uid;
    EXPECT_NE(two->uid, five->uid);
    EXPECT_EQ(storage.angles(2).size(), 1u);
    EXPECT_DOUBLE_EQ(storage.angles(2)[0].anglesDeg[3], 42.5);
    EXPECT_EQ(storage.jointSummary(2).size(), 1u);
    EXPECT_EQ(storage.resultFile(2, "angles.csv").value_or(""), "time_s\n");
    for (const auto& [table, rows] : std::vector<std::pair<std::string, int64_t>>{
             {"subjects", 1}, {"sessions", 2}, {"samples", 3}, {"angles", 1},
             {"joint_summary", 1}, {"reports", 1}, {"result_files", 1}, {"jobs", 2}})
      EXPECT_EQ(rowCount(db(), table), rows) << table;
    const auto job = storage.jobForSession(5);
    ASSERT_TRUE(job);
    EXPECT_EQ(job->id, 9);
    EXPECT_EQ(job->state, JobState::Queued);
    ASSERT_TRUE(storage.job(3));
    EXPECT_EQ(storage.job(3)->sessionId, 2);

    // Delete the newest session: the next one is 6, not 5 again; its uid is new too.
    storage.deleteSession(5);
    newId = storage.createSession(0, "sim", 1767400000);
    EXPECT_EQ(newId, 6);
    EXPECT_NE(storage.session(newId)->uid, five->uid);
    // Jobs likewise: job 9 went with session 5; the next job is 10.
    EXPECT_EQ(storage.enqueueJob(newId), 10);
  }
  Storage reopened(db());  // the sequence is in the file, not in the connection
  reopened.deleteSession(newId);
  EXPECT_EQ(reopened.createSession(0, "sim", 1767500000), 7);
}

TEST_F(StorageTest, VersionFourSessionGetsItsMountingAfterTheMigration) {
  Storage::createAtVersion(db(), 4,
                           "INSERT INTO sessions(id, state, started_at, started_unix, duration_s,"
                           " body_from_camera) VALUES(4, 'done', '2026-01-01T00:00:00Z',"
                           " 1767225600, 3.0, '1 0 0 0 1 0 0 0 1');");
  Storage storage(db());
  EXPECT_EQ(storage.schemaVersion(), Storage::currentSchemaVersion());
  ASSERT_TRUE(storage.session(4)->bodyFromCamera);
  EXPECT_EQ(storage.session(4)->mounting, "");
  const std::string mounting = R"({"calibrated":true,"status":"calibrated","tilt_deg":19.8})";
  storage.setSessionMounting(4, mounting);
  EXPECT_EQ(storage.session(4)->mounting, mounting);
  EXPECT_EQ(storage.sessions(0, 10).front().mounting, mounting);
}

TEST_F(StorageTest, RefusesASchemaNewerThanThisBuild) {
  const int newer = Storage::currentSchemaVersion() + 1;
  Storage::createAtVersion(db(), newer);
  try {
    Storage storage(db());
    FAIL() << "opened a newer schema";
  } catch (const StorageError& e) {
    EXPECT_EQ(std::string(e.what()), db() + ": database schema version " + std::to_string(newer) +
                                         " is newer than this armcapd (" +
                                         std::to_string(newer - 1) + "): upgrade armcapd");
  }
}

TEST_F(StorageTest, UnopenableFileIsAStorageError) {
  EXPECT_THROW(Storage("/nonexistent/dir/armcap.db"), StorageError);
}

TEST_F(StorageTest, SessionLifeCycleAndListing) {
  Storage storage(db());
  SubjectRow subject;
  subject.name = "P01";
  subject.upperArmLength_m = 0.3;
  const int64_t subjectId = storage.addSubject(subject);
  ASSERT_TRUE(storage.subject(subjectId));
  EXPECT_EQ(storage.subject(subjectId)->name, "P01");
  EXPECT_EQ(storage.findOrAddSubject(subject), subjectId);
  subject.mass_kg = 60;
  EXPECT_NE(storage.findOrAddSubject(subject), subjectId);
  EXPECT_DOUBLE_EQ(storage.subject(subjectId)->upperArmLength_m, 0.3);

  const int64_t a = storage.createSession(subjectId, "sim", 1765522862.0);
  const int64_t b = storage.createSession(subjectId, "sim", 1765522962.0);
  auto info = storage.session(a);
  ASSERT_TRUE(info);
  EXPECT_EQ(info->state, SessionState::Recording);
  EXPECT_FALSE(info->bodyFromCamera);
  storage.setBodyFromCamera(a, {1, 0, 0, 0, -0.5, 0.25, 0, 0, -1});
  ASSERT_TRUE(storage.session(a)->bodyFromCamera);
  EXPECT_DOUBLE_EQ((*storage.session(a)->bodyFromCamera)[5], 0.25);
  EXPECT_EQ(info->startedAt, "2025-12-12T07:01:02Z");
  std::vector<SampleRow> rows;
  for (int k = 0; k < 61; ++k) rows.push_back(makeSample(k));
  storage.insertSamples(a, rows);
  storage.finishSession(a, EndReason::CameraLost, true);
  info = storage.session(a);
  EXPECT_EQ(info->state, SessionState::Queued);
  EXPECT_EQ(info->endReason, EndReason::CameraLost);
  EXPECT_TRUE(info->cutShort);
  EXPECT_NEAR(info->duration_s, 2.0, 1e-9);  // 60 intervals of 1/30 s
  EXPECT_EQ(info->sampleCount, 61);

  const auto all = storage.sessions(0, 10);
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].id, b);  // newest first
  EXPECT_EQ(storage.sessions(1765522900.0, 10).size(), 1u);
  EXPECT_EQ(storage.sessions(0, 1).size(), 1u);

  storage.enqueueJob(a);
  EXPECT_TRUE(storage.deleteSession(a));
  EXPECT_FALSE(storage.session(a));
  EXPECT_EQ(storage.sampleCount(a), 0);  // cascaded
  EXPECT_EQ(storage.queueLength(), 0);
  EXPECT_FALSE(storage.deleteSession(a));
}

TEST_F(StorageTest, SamplesRoundTripWithMissingMarkersAndTruth) {
  Storage storage(db());
  const int64_t id = storage.createSession(0, "sim", 1.7e9);
  SampleRow seen = makeSample(0);
  SampleRow hidden = makeSample(1);
  hidden.markers[1] = MarkerObservation{};  // elbow lost: NaN everywhere, state 0
  hidden.truthDeg = std::array<double, 4>{10.5, -3.25, 0, 90};
  storage.insertSamples(id, {seen, hidden});
  const auto back = storage.samples(id);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_DOUBLE_EQ(back[0].deviceTime_s, seen.deviceTime_s);
  EXPECT_DOUBLE_EQ(back[0].markers[2].u_px, seen.markers[2].u_px);
  EXPECT_DOUBLE_EQ(back[0].markers[2].position_m.x, 0.2);
  EXPECT_EQ(back[0].markers[1].state, 2);
  EXPECT_FALSE(back[0].truthDeg);
  EXPECT_TRUE(std::isnan(back[1].markers[1].u_px));
  EXPECT_TRUE(std::isnan(back[1].markers[1].position_m.z));
  EXPECT_EQ(back[1].markers[1].state, 0);
  ASSERT_TRUE(back[1].truthDeg);
  EXPECT_DOUBLE_EQ((*back[1].truthDeg)[1], -3.25);
  const auto truth = storage.truthAngles(id);
  ASSERT_EQ(truth.size(), 1u);
  EXPECT_DOUBLE_EQ(truth[0].time_s, hidden.deviceTime_s);
  EXPECT_DOUBLE_EQ(truth[0].anglesDeg[3], 90);
}

TEST_F(StorageTest, ResultsReplaceEarlierResults) {
  Storage storage(db());
  const int64_t id = storage.createSession(0, "sim", 1.7e9);
  SessionResult result;
  result.angles = {{0.0, {1, 2, 3, 4}}, {1.0 / 30, {1.5, kMissing, 3, 4}}};
  result.summary = {{"elbow_flexion", 4, 4, 0}, {"shoulder_flexion", 1, 1.5, 0.5}};
  result.reportJson = "{\"ok\": true}";
  result.files = {{"angles.csv", "time_s,...\n"}};
  storage.storeResult(id, result);
  storage.storeResult(id, result);  // again: no duplicate rows
  const auto angles = storage.angles(id);
  ASSERT_EQ(angles.size(), 2u);
  EXPECT_TRUE(std::isnan(angles[1].anglesDeg[1]));
  EXPECT_DOUBLE_EQ(angles[1].anglesDeg[0], 1.5);
  const auto summary = storage.jointSummary(id);
  ASSERT_EQ(summary.size(), 2u);
  EXPECT_EQ(summary[0].joint, "shoulder_flexion");  // algo/kinematics.md order
  EXPECT_EQ(storage.resultFile(id, "angles.csv").value(), "time_s,...\n");
  EXPECT_FALSE(storage.resultFile(id, "nope"));
}

TEST_F(StorageTest, JobsRetryThenFailWithTheirReason) {
  Storage storage(db());
  const int64_t s = storage.createSession(0, "sim", 1.7e9);
  storage.finishSession(s, EndReason::Button, false);
  const int64_t j = storage.enqueueJob(s);
  EXPECT_EQ(storage.enqueueJob(s), j);  // no duplicate while queued
  EXPECT_EQ(storage.queueLength(), 1);
  for (int attempt = 1; attempt <= 3; ++attempt) {
    auto claimed = storage.claimNextJob();
    ASSERT_TRUE(claimed);
    EXPECT_EQ(claimed->tries, attempt);
    EXPECT_EQ(storage.session(s)->state, SessionState::Processing);
    EXPECT_FALSE(storage.claimNextJob());  // one at a time
    storage.finishJob(j, false, "IK diverged", 3);
  }
  EXPECT_EQ(storage.job(j)->state, JobState::Failed);
  EXPECT_EQ(storage.job(j)->error, "IK diverged");
  EXPECT_EQ(storage.session(s)->state, SessionState::Failed);
  EXPECT_EQ(storage.session(s)->error, "IK diverged");
  EXPECT_EQ(storage.queueLength(), 0);
  // Queued again by hand (POST /process): a new job.
  const int64_t again = storage.enqueueJob(s);
  EXPECT_NE(again, j);
  storage.claimNextJob();
  storage.requeueJob(again);  // a recording started: no try is used up
  EXPECT_EQ(storage.job(again)->tries, 0);
  storage.claimNextJob();
  storage.finishJob(again, true, "", 3);
  EXPECT_EQ(storage.session(s)->state, SessionState::Done);
}

TEST_F(StorageTest, RecoveryAfterCrashInterruptsAndRequeues) {
  const int64_t maxTries = 2;
  {
    Storage storage(db());
    const int64_t recording = storage.createSession(0, "sim", 1.7e9);
    storage.insertSamples(recording, {makeSample(0), makeSample(30)});
    const int64_t done = storage.createSession(0, "sim", 1.7e9);
    storage.finishSession(done, EndReason::Button, false);
    storage.enqueueJob(done);
    storage.claimNextJob();  // running when the "crash" happens
  }
  Storage storage(db());
  RecoveryReport report = storage.recoverAfterCrash(maxTries);
  EXPECT_EQ(report.interruptedSessions, 1);
  EXPECT_EQ(report.requeuedJobs, 1);
  EXPECT_EQ(report.failedJobs, 0);
  EXPECT_EQ(storage.session(1)->state, SessionState::Interrupted);
  EXPECT_TRUE(storage.session(1)->cutShort);
  EXPECT_EQ(storage.session(1)->endReason, EndReason::Interrupted);
  EXPECT_NEAR(storage.session(1)->duration_s, 1.0, 1e-9);
  EXPECT_EQ(storage.session(2)->state, SessionState::Queued);
  EXPECT_EQ(storage.queueLength(), 2);  // the cut session is queued too
  // Second crash while the requeued job runs: its tries are used up.
  auto first = storage.claimNextJob();
  ASSERT_TRUE(first);
  EXPECT_EQ(first->sessionId, 2);
  EXPECT_EQ(first->tries, 2);
  report = storage.recoverAfterCrash(maxTries);
  EXPECT_EQ(report.failedJobs, 1);
  EXPECT_EQ(storage.session(2)->state, SessionState::Failed);
  EXPECT_NE(storage.session(2)->error.find("interrupted 2 times"), std::string::npos);
}

TEST_F(StorageTest, SampleWriterBatchesAndFlushes) {
  const int64_t id = Storage(db()).createSession(0, "sim", 1.7e9);
  SampleWriterSettings settings;
  settings.batchInterval_s = 0.2;
  settings.batchMaxSamples = 10;
  SampleWriter writer(db(), settings);
  for (int k = 0; k < 95; ++k) EXPECT_TRUE(writer.push(id, makeSample(k)));
  writer.flush();
  Storage reader(db());
  EXPECT_EQ(reader.sampleCount(id), 95);
  const SampleWriterStats stats = writer.stats();
  EXPECT_EQ(stats.written, 95u);
  EXPECT_EQ(stats.dropped, 0u);
  EXPECT_GE(stats.batches, 1u);
  EXPECT_LE(stats.batches, 95u);
  // A lone sample still reaches the disk within the batch interval, without flush().
  writer.push(id, makeSample(1000));
  for (int i = 0; i < 50 && reader.sampleCount(id) < 96; ++i) ::usleep(20000);
  EXPECT_EQ(reader.sampleCount(id), 96);
}

TEST_F(StorageTest, SampleWriterDropsInsteadOfBlockingWhenFull) {
  const int64_t id = Storage(db()).createSession(0, "sim", 1.7e9);
  SampleWriterSettings settings;
  settings.batchInterval_s = 1.0;
  settings.batchMaxSamples = 100000;  // never wakes early
  settings.maxQueued = 5;
  SampleWriter writer(db(), settings);
  int accepted = 0;
  for (int k = 0; k < 8; ++k) accepted += writer.push(id, makeSample(k)) ? 1 : 0;
  EXPECT_EQ(accepted, 5);
  EXPECT_EQ(writer.stats().dropped, 3u);
}

// kill -9 a writer at random moments: every batch it reported committed must survive and
// the file must pass PRAGMA integrity_check.
TEST_F(StorageTest, KillNineNeverLosesCommittedSamples) {
  std::mt19937 random(1234);
  int64_t frame = 0;
  { Storage(db()).createSession(0, "sim", 1.7e9); }
  for (int round = 0; round < 8; ++round) {
    int pipeFds[2];
    ASSERT_EQ(::pipe(pipeFds), 0);
    const int64_t firstFrame = frame;
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      ::close(pipeFds[0]);
      Storage storage(db());
      for (int64_t f = firstFrame;; f += 20) {
        std::vector<SampleRow> rows;
        for (int k = 0; k < 20; ++k) rows.push_back(makeSample(f + k));
        storage.insertSamples(1, rows);
        const int64_t committedUpTo = f + 20;
        if (::write(pipeFds[1], &committedUpTo, sizeof committedUpTo) != sizeof committedUpTo)
          ::_exit(1);
      }
    }
    ::close(pipeFds[1]);
    // The kill lands at a random moment after the child's first commit: killed before it
    // (a slow sanitizer build, a loaded machine), a round would prove nothing.
    int64_t reported = firstFrame;
    int64_t value = 0;
    pollfd firstCommit{pipeFds[0], POLLIN, 0};
    if (::poll(&firstCommit, 1, 10000) == 1 &&
        ::read(pipeFds[0], &value, sizeof value) == sizeof value)
      reported = value;
    ::usleep(random() % 150000);
    ::kill(child, SIGKILL);
    int status = 0;
    ::waitpid(child, &status, 0);
    while (::read(pipeFds[0], &value, sizeof value) == sizeof value) reported = value;
    ::close(pipeFds[0]);

    Storage storage(db());
    ASSERT_EQ(storage.integrityCheck(), "ok") << "round " << round;
    const int64_t count = storage.sampleCount(1);
    EXPECT_GE(count, reported) << "round " << round << ": committed samples lost";
    EXPECT_EQ(count % 20, 0) << "half a transaction is visible";
    frame = count;
  }
  EXPECT_GT(frame, 0);
}

// Issue 9, disk full: a write refused for want of room is a StorageError that says so
// (full()), unlike other refusals, and leaves the connection usable: the transaction is
// rolled back, not left open to swallow the next call.
TEST_F(StorageTest, FullDatabaseIsAStorageErrorOfItsOwnKind) {
  const int64_t id = Storage(db()).createSession(0, "sim", 1.7e9);
  const int pages = pageCount(db());
  ASSERT_GT(pages, 0);
  PageLimit limit(pages + 2);
  Storage storage(db());
  std::vector<SampleRow> rows;
  for (int k = 0; k < 2000; ++k) rows.push_back(makeSample(k));  // ~60 pages of samples
  try {
    storage.insertSamples(id, rows);
    FAIL() << "2000 samples fitted in 2 pages";
  } catch (const StorageError& e) {
    EXPECT_TRUE(e.full()) << e.what();
    EXPECT_NE(std::string(e.what()).find("database or disk is full"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(storage.sampleCount(id), 0);  // all or nothing
  // The same connection goes on: a small write fits, and is its own transaction.
  storage.insertSamples(id, {makeSample(0)});
  EXPECT_EQ(storage.sampleCount(id), 1);
  // Any other refusal is not "full": samples of a session that does not exist (foreign key).
  try {
    storage.insertSamples(id + 100, {makeSample(1)});
    FAIL() << "samples of a missing session were stored";
  } catch (const StorageError& e) {
    EXPECT_FALSE(e.full()) << e.what();
  }
  EXPECT_EQ(storage.integrityCheck(), "ok");
}

// Issue 9, disk full while recording, at the writer: batches that do not fit are refused
// whole and counted as full; every batch committed before them is kept, sample for sample,
// and the file stays intact. Once there is room again a writer stores the next session.
TEST_F(StorageTest, SampleWriterOnAFullDiskKeepsEveryCommittedBatch) {
  const int64_t id = Storage(db()).createSession(0, "sim", 1.7e9);
  const int pages = pageCount(db());
  ASSERT_GT(pages, 0);
  SampleWriterStats stats;
  int64_t pushed = 0;
  {
    PageLimit limit(pages + 12);  // room for a few hundred samples
    SampleWriterSettings settings;
    settings.batchInterval_s = 0.05;
    settings.batchMaxSamples = 16;
    SampleWriter writer(db(), settings);
    // 16 at a time, each flushed, until the first refusal (bounded: 12 pages hold far
    // fewer than 40 000 samples).
    while (writer.stats().failures == 0 && pushed < 40000) {
      for (int k = 0; k < 16; ++k) ASSERT_TRUE(writer.push(id, makeSample(pushed++)));
      writer.flush();
    }
    stats = writer.stats();
  }
  ASSERT_GE(stats.failures, 1u) << pushed << " samples fitted";
  EXPECT_EQ(stats.fullFailures, stats.failures);
  EXPECT_NE(stats.lastError.find("database or disk is full"), std::string::npos) << stats.lastError;
  EXPECT_GT(stats.written, 0u);
  EXPECT_LT(stats.written, static_cast<uint64_t>(pushed));

  Storage reader(db());
  EXPECT_EQ(reader.integrityCheck(), "ok");
  const std::vector<SampleRow> kept = reader.samples(id);
  ASSERT_EQ(kept.size(), stats.written);
  // The committed batches are the first ones pushed: frames 0 .. written-1, each whole.
  for (size_t k = 0; k < kept.size(); ++k) {
    ASSERT_EQ(kept[k].frameNumber, static_cast<int64_t>(k));
    EXPECT_DOUBLE_EQ(kept[k].markers[2].u_px, makeSample(k).markers[2].u_px);
  }

  // Space returns (no limit on new connections): the next session is stored in full.
  const int64_t next = reader.createSession(0, "sim", 1.7e9 + 60);
  SampleWriter writer(db(), SampleWriterSettings{});
  for (int k = 0; k < 100; ++k) writer.push(next, makeSample(k));
  writer.flush();
  EXPECT_EQ(writer.stats().failures, 0u);
  EXPECT_EQ(reader.sampleCount(next), 100);
  EXPECT_EQ(reader.sampleCount(id), static_cast<int64_t>(stats.written));
}

// The change feed the clinic hub pulls: every change to a session (or its result) gets a new
// number above all earlier ones, a DELETE never lets a number come back, and a puller at a
// cursor sees exactly the sessions changed since, in change order.
TEST_F(StorageTest, ChangeNumbersRiseWithEveryChangeAndAreNeverReused) {
  // Sessions older than the change numbers are numbered in id order by the migration.
  Storage::createAtVersion(db(), 6,
                           "INSERT INTO sessions(id, state, started_at, started_unix)"
                           " VALUES(3, 'done', '2026-01-01T00:00:00Z', 1767225600),"
                           " (5, 'failed', '2026-01-02T00:00:00Z', 1767312000);");
  Storage storage(db());
  EXPECT_EQ(storage.session(3)->changeNumber, 1);
  EXPECT_EQ(storage.session(5)->changeNumber, 2);

  const int64_t a = storage.createSession(0, "sim", 1767400000);
  const int64_t created = storage.session(a)->changeNumber;
  EXPECT_EQ(created, 3);
  storage.insertSamples(a, {makeSample(0), makeSample(1)});
  EXPECT_EQ(storage.session(a)->changeNumber, created) << "samples alone are not a change";
  storage.finishSession(a, EndReason::Button, false);
  const int64_t finished = storage.session(a)->changeNumber;
  EXPECT_GT(finished, created);
  SessionResult result;
  result.angles = {AngleRow{0.0, {1, 2, 3, 4}}};
  result.reportJson = "{}";
  storage.storeResult(a, result);
  const int64_t stored = storage.session(a)->changeNumber;
  EXPECT_GT(stored, finished);
  storage.setSessionState(a, SessionState::Done);
  const int64_t done = storage.session(a)->changeNumber;
  EXPECT_GT(done, stored);

  // A puller at cursor 2 sees session a once, at its latest number; at `done`, nothing.
  const std::vector<SessionInfo> changed = storage.sessionsChangedAfter(2, 100);
  ASSERT_EQ(changed.size(), 1u);
  EXPECT_EQ(changed[0].id, a);
  EXPECT_EQ(changed[0].changeNumber, done);
  EXPECT_TRUE(storage.sessionsChangedAfter(done, 100).empty());
  // Change order, and the limit pages through it.
  storage.setSessionState(3, SessionState::Queued);
  const std::vector<SessionInfo> page = storage.sessionsChangedAfter(0, 2);
  ASSERT_EQ(page.size(), 2u);
  EXPECT_EQ(page[0].id, 5);
  EXPECT_EQ(page[1].id, a);
  EXPECT_EQ(storage.sessionsChangedAfter(page[1].changeNumber, 2).at(0).id, 3);

  // Deleting the session holding the largest number does not hand that number out again.
  const int64_t largest = storage.session(3)->changeNumber;
  storage.deleteSession(3);
  const int64_t b = storage.createSession(0, "sim", 1767500000);
  EXPECT_GT(storage.session(b)->changeNumber, largest);
  Storage reopened(db());  // the counter is in the file
  reopened.setSessionState(b, SessionState::Failed, "x");
  EXPECT_EQ(reopened.session(b)->changeNumber, largest + 2);
}

namespace {

// A done session started at startedUnix_s with `samples` samples and a stored result.
int64_t doneSession(Storage& storage, double startedUnix_s, int samples) {
  const int64_t id = storage.createSession(0, "sim", startedUnix_s);
  std::vector<SampleRow> rows;
  for (int f = 0; f < samples; ++f) rows.push_back(makeSample(f));
  storage.insertSamples(id, rows);
  storage.finishSession(id, EndReason::Button, false);
  SessionResult result;
  result.angles = {AngleRow{0.0, {1, 2, 3, 4}}, AngleRow{1.0 / 30, {1.5, 2, 3, 4}}};
  result.summary = {{"shoulder_flexion", 1, 1.5, 0.5, 12.0}};
  result.reportJson = "{\"ok\": true}";
  result.metrics = SessionMetricsRow{"ok", 1.0, 1, 1, {{"duration_s", 1.25, kMissing, 1}}, {}};
  result.files = {{"angles.csv", "time_s,...\n"}, {"markers.trc", "PathFileType\t4\n"},
                  {"report.json", "{\"ok\": true}"}, {"metrics.json", "{}"}};
  storage.storeResult(id, result);
  storage.setSessionState(id, SessionState::Done);
  return id;
}

}  // namespace

// The hub's acknowledgement is recorded only for a finished session with exactly the samples
// the hub says it holds, and changes no change number.
TEST_F(StorageTest, HubAcknowledgementNeedsTheSessionsSampleCountAndIsNoChange) {
  Storage storage(db());
  const double now = 1.8e9;
  const int64_t done = doneSession(storage, now - 86400, 5);
  const int64_t recording = storage.createSession(0, "sim", now);
  storage.insertSamples(recording, {makeSample(0)});
  const SessionInfo before = *storage.session(done);
  const int64_t recordingChange = storage.session(recording)->changeNumber;

  EXPECT_EQ(storage.acknowledgeHeld(before.uid, 4, now), HeldAcknowledgement::SampleCountDiffers);
  EXPECT_EQ(storage.acknowledgeHeld(storage.session(recording)->uid, 1, now),
            HeldAcknowledgement::StillRecording);
  EXPECT_EQ(storage.acknowledgeHeld("00000000-0000-4000-8000-000000000000", 5, now),
            HeldAcknowledgement::NoSuchSession);
  EXPECT_TRUE(storage.sessionsHeldByHub(now).empty());
  EXPECT_EQ(storage.acknowledgeHeld(before.uid, 5, now), HeldAcknowledgement::Recorded);
  EXPECT_EQ(storage.acknowledgeHeld(before.uid, 5, now + 10), HeldAcknowledgement::Recorded);  // again
  EXPECT_EQ(rowCount(db(), "hub_holds"), 1);
  EXPECT_EQ(storage.session(done)->changeNumber, before.changeNumber);
  EXPECT_EQ(storage.session(recording)->changeNumber, recordingChange);
  EXPECT_TRUE(storage.sessionsChangedAfter(std::max(before.changeNumber, recordingChange), 10).empty());
}

// Acknowledged and old: samples and result files go, the session, its angles, summary,
// report and metrics stay with the same change number and sample count. Acknowledged but
// young, old but not acknowledged, or not done: all kept.
TEST_F(StorageTest, RetentionRemovesOnlyOldSessionsTheHubHolds) {
  Storage storage(db());
  const double now = 1.8e9;
  const double cutoff = now - 30 * 86400.0;  // retention_days = 30
  const int64_t oldHeld = doneSession(storage, cutoff - 1, 6);
  const int64_t youngHeld = doneSession(storage, cutoff + 1, 4);
  const int64_t oldNotHeld = doneSession(storage, cutoff - 100, 3);
  const int64_t oldQueued = doneSession(storage, cutoff - 200, 2);
  for (int64_t id : {oldHeld, youngHeld, oldQueued})
    ASSERT_EQ(storage.acknowledgeHeld(storage.session(id)->uid, storage.sampleCount(id), now),
              HeldAcknowledgement::Recorded);
  storage.enqueueJob(oldQueued);  // processed again: its samples are needed
  storage.setSessionState(oldQueued, SessionState::Queued);

  const std::vector<SessionInfo> due = storage.sessionsHeldByHub(cutoff);
  ASSERT_EQ(due.size(), 1u);
  EXPECT_EQ(due[0].id, oldHeld);
  const SessionInfo before = *storage.session(oldHeld);
  EXPECT_FALSE(before.samplesRemoved);
  EXPECT_FALSE(storage.removeHeldSamples(youngHeld, cutoff, now));
  EXPECT_FALSE(storage.removeHeldSamples(oldNotHeld, cutoff, now));
  EXPECT_FALSE(storage.removeHeldSamples(oldQueued, cutoff, now));
  ASSERT_TRUE(storage.removeHeldSamples(oldHeld, cutoff, now));
  EXPECT_FALSE(storage.removeHeldSamples(oldHeld, cutoff, now));  // once

  const SessionInfo after = *storage.session(oldHeld);
  EXPECT_TRUE(after.samplesRemoved);
  EXPECT_EQ(after.sampleCount, 6);  // still the samples captured
  EXPECT_EQ(after.changeNumber, before.changeNumber);
  EXPECT_EQ(after.state, SessionState::Done);
  EXPECT_TRUE(storage.samples(oldHeld).empty());
  EXPECT_FALSE(storage.resultFile(oldHeld, "angles.csv"));
  EXPECT_FALSE(storage.resultFile(oldHeld, "markers.trc"));
  EXPECT_EQ(storage.resultFile(oldHeld, "report.json").value_or(""), "{\"ok\": true}");
  EXPECT_EQ(storage.resultFile(oldHeld, "metrics.json").value_or(""), "{}");
  EXPECT_EQ(storage.angles(oldHeld).size(), 2u);
  EXPECT_EQ(storage.jointSummary(oldHeld).size(), 1u);
  ASSERT_TRUE(storage.sessionMetrics(oldHeld));
  EXPECT_DOUBLE_EQ(storage.sessionMetrics(oldHeld)->measures.at(0).median, 1.25);
  EXPECT_TRUE(storage.sessionsHeldByHub(cutoff).empty());
  // A puller sees no change; a repeated acknowledgement of the count it holds is fine.
  for (const SessionInfo& changed : storage.sessionsChangedAfter(before.changeNumber, 10))
    EXPECT_NE(changed.id, oldHeld);
  EXPECT_EQ(storage.acknowledgeHeld(after.uid, 6, now), HeldAcknowledgement::Recorded);
  EXPECT_TRUE(storage.session(oldHeld)->samplesRemoved);

  for (int64_t id : {youngHeld, oldNotHeld, oldQueued}) {
    EXPECT_FALSE(storage.session(id)->samplesRemoved) << id;
    EXPECT_EQ(static_cast<int64_t>(storage.samples(id).size()), storage.session(id)->sampleCount) << id;
    EXPECT_TRUE(storage.resultFile(id, "angles.csv")) << id;
  }
  // The young one's time comes: then it goes too.
  EXPECT_TRUE(storage.removeHeldSamples(youngHeld, cutoff + 2, now));
  // Deleting a session takes its acknowledgement with it.
  storage.deleteSession(oldHeld);
  EXPECT_EQ(rowCount(db(), "hub_holds"), 2);
}
