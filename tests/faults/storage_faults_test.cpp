// Fault tests of the real armcapd's storage (issue 9): a full disk while recording, and a
// corrupted, foreign or newer database file at start (label system).
#include "fault_daemon.h"

#include <armcap/daemon/storage.h>

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <nlohmann/json.hpp>

#include <sys/mount.h>

#include <cerrno>
#include <cstring>
#include <random>

using namespace armcap::daemon;
using namespace armcap::test;

namespace {

// Writes zeros into path until the filesystem refuses (ENOSPC); the bytes written.
long long fillDisk(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return -1;
  const std::vector<char> block(4096, 0);
  long long total = 0;
  for (;;) {
    const ssize_t n = ::write(fd, block.data(), block.size());
    if (n <= 0) break;
    total += n;
  }
  ::close(fd);
  return total;
}

// A tmpfs of size_kB on dir, lazily unmounted at scope exit (the daemon may still hold it).
struct TinyFilesystem {
  fs::path dir;
  bool mounted = false;
  std::string error;  ///< why not, when not mounted
  TinyFilesystem(const fs::path& where, int size_kB) : dir(where) {
    fs::create_directories(dir);
    const std::string options = "size=" + std::to_string(size_kB) + "k";
    mounted = ::mount("tmpfs", dir.c_str(), "tmpfs", 0, options.c_str()) == 0;
    if (!mounted) error = std::strerror(errno);
  }
  ~TinyFilesystem() {
    if (mounted) ::umount2(dir.c_str(), MNT_DETACH);
  }
};

nlohmann::json statusOf(FaultDaemon& daemon) {
  const auto answer = daemon.get("/api/v1/status");
  if (answer.first != 200) return nlohmann::json::object();
  return nlohmann::json::parse(answer.second, nullptr, false);
}

// Polls /api/v1/status until its "state" is `state` or timeout_s passes.
bool waitForState(FaultDaemon& daemon, const std::string& state, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    const nlohmann::json status = statusOf(daemon);
    if (status.is_object() && status.value("state", "") == state) return true;
    pause_s(0.1);
  }
  return false;
}

// Starts the daemon, presses the button and waits until session 1 has committed samples.
void startRecording(FaultDaemon& daemon) {
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  daemon.press();
  ASSERT_TRUE(waitForDb(daemon.database(), 20, [](Storage& s) { return s.sampleCount(1) > 30; }))
      << daemon.log();
}

// Frees the filler: the box must go idle by itself and record session 2, then stop cleanly.
void expectRecordingOnceSpaceReturns(FaultDaemon& daemon, const fs::path& filler) {
  fs::remove(filler);
  ASSERT_TRUE(waitForState(daemon, "idle", 15)) << statusOf(daemon).dump() << daemon.log();
  EXPECT_TRUE(statusOf(daemon).value("/storage/ok"_json_pointer, false));
  daemon.press();
  EXPECT_TRUE(waitForDb(daemon.database(), 20, [](Storage& s) { return s.sampleCount(2) > 10; }))
      << daemon.log();
  EXPECT_EQ(daemon.terminate(), 0) << daemon.log();
}

// The daemon must refuse a database it did not write, and stay up to say so: READY=1, the
// watchdog fed, /healthz 200, /api/v1/status in fault with the reason, the fault LED, every
// session refused, the endpoints that need the database 503 with a JSON error; and the
// file's bytes unchanged, no journal or WAL beside it.
void expectUpInFaultUnchanged(FaultDaemon& daemon, const std::string& expectedMessage) {
  const std::string before = slurp(daemon.database());
  ASSERT_FALSE(before.empty());
  daemon.watchdogUsec = "1000000";  // fed every 0.5 s
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1", 30), "") << daemon.log();
  ASSERT_TRUE(daemon.running()) << "armcapd exited on a database it cannot use\n" << daemon.log();
  EXPECT_GE(daemon.countNotify("WATCHDOG=1", 2.0), 2) << daemon.log();
  EXPECT_EQ(daemon.get("/healthz").first, 200);

  const nlohmann::json status = statusOf(daemon);
  EXPECT_EQ(status.value("state", ""), "fault") << status.dump();
  const std::string fault = status.value("fault", "");
  EXPECT_EQ(fault.rfind("database refused: ", 0), 0u) << fault;
  EXPECT_NE(fault.find(expectedMessage), std::string::npos) << fault;
  EXPECT_NE(fault.find(daemon.database()), std::string::npos) << fault;
  EXPECT_FALSE(status.value("/storage/ok"_json_pointer, true)) << status.dump();
  EXPECT_TRUE(daemon.ledSeen("fault")) << daemon.leds();
  EXPECT_EQ(daemon.leds().find("recording=1"), std::string::npos) << daemon.leds();

  // Sessions are refused, by the button and by the API (409 with the reason).
  daemon.press();
  const auto start = daemon.get("/api/v1/sessions/start", true);
  EXPECT_EQ(start.first, 409) << start.second;
  EXPECT_NE(start.second.find("database refused"), std::string::npos) << start.second;
  EXPECT_EQ(statusOf(daemon).value("state", ""), "fault");
  // What needs the database answers 503 with a JSON error, and the daemon stays up.
  for (const char* path : {"/api/v1/sessions", "/api/v1/sessions/1"}) {
    const auto answer = daemon.get(path);
    EXPECT_EQ(answer.first, 503) << path << ": " << answer.second;
    const nlohmann::json body = nlohmann::json::parse(answer.second, nullptr, false);
    EXPECT_TRUE(body.is_object() && body.contains("error") && body.contains("detail"))
        << path << ": " << answer.second;
  }
  const auto process = daemon.get("/api/v1/sessions/1/process", true);
  EXPECT_EQ(process.first, 503) << process.second;
  // Monitoring still answers, and says what is wrong (it answered 503 before).
  const auto metrics = daemon.get("/metrics");
  EXPECT_EQ(metrics.first, 200) << metrics.second;
  EXPECT_NE(metrics.second.find("\narmcap_storage_ok 0\n"), std::string::npos) << metrics.second;
  EXPECT_NE(metrics.second.find("armcap_state{state=\"fault\"} 1\n"), std::string::npos)
      << metrics.second;
  EXPECT_TRUE(daemon.running()) << daemon.log();

  EXPECT_EQ(daemon.terminate(), 0) << daemon.log();
  const std::string log = daemon.log();
  EXPECT_NE(log.find("storage: "), std::string::npos) << log;
  EXPECT_NE(log.find(expectedMessage), std::string::npos) << log;
  EXPECT_EQ(slurp(daemon.database()), before) << "the database file was modified";
  for (const char* suffix : {"-wal", "-shm", "-journal"})
    EXPECT_FALSE(fs::exists(daemon.database() + suffix)) << suffix << " created beside it";
}

}  // namespace

// Expectation: random bytes where armcap.db should be are refused with SQLite's "file is not
// a database" and never overwritten; the daemon stays up in fault.
TEST(StorageFaults, RandomBytesDatabaseIsRefusedAndKept) {
  FaultDaemon daemon("randombytes");
  fs::create_directories(daemon.stateDir);
  std::mt19937 random(9);
  std::string bytes(64 * 1024, '\0');
  for (char& c : bytes) c = static_cast<char>(random() & 0xff);
  std::ofstream(daemon.database(), std::ios::binary) << bytes;
  expectUpInFaultUnchanged(daemon, "file is not a database");
}

// Expectation: a valid SQLite file of another application (its own tables, user_version 0)
// is refused as foreign; no armcap table is added to it and WAL mode is not switched on.
// The daemon stays up in fault.
TEST(StorageFaults, ForeignSqliteDatabaseIsRefusedAndKept) {
  FaultDaemon daemon("foreign");
  fs::create_directories(daemon.stateDir);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(daemon.database().c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db,
                         "CREATE TABLE contacts(id INTEGER PRIMARY KEY, name TEXT);"
                         "INSERT INTO contacts(name) VALUES ('Ada'), ('Grace');",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  expectUpInFaultUnchanged(daemon, "not an armcap database");
}

// Expectation: a database written by a newer armcapd (user_version above this build's) is
// refused with "upgrade armcapd" and left byte for byte as it was (not even WAL switched on).
// The daemon stays up in fault.
TEST(StorageFaults, NewerSchemaVersionIsRefusedAndKept) {
  FaultDaemon daemon("newer");
  fs::create_directories(daemon.stateDir);
  {
    Storage storage(daemon.database());  // a real armcap database of this version
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(daemon.database().c_str(), &db), SQLITE_OK);
  const std::string bump = "PRAGMA journal_mode=DELETE; PRAGMA user_version = " +
                           std::to_string(Storage::currentSchemaVersion() + 5) + ";";
  ASSERT_EQ(sqlite3_exec(db, bump.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  expectUpInFaultUnchanged(daemon, "upgrade armcapd");
}

// Expectation (issue 9): with an unusable database the daemon stays up in fault state
// rather than exiting (systemd would restart it in a loop, the LEDs would go dark and the
// dashboard would not say why), and it never writes to the file.
TEST(StorageFaults, UnusableDatabaseLeavesTheDaemonUpInFault) {
  FaultDaemon daemon("faultup");
  fs::create_directories(daemon.stateDir);
  std::ofstream(daemon.database(), std::ios::binary) << std::string(8192, 'x');
  expectUpInFaultUnchanged(daemon, "file is not a database");
}

// Expectation: the disk fills while recording. The session is closed (storage_full, cut
// short) and kept up to the last good batch, the fault LED is lit and /api/v1/status names
// the full storage, a press or POST start does not start a session until space returns, and
// the database stays intact. Needs a small filesystem: a 4 MiB tmpfs, which needs root (or
// CAP_SYS_ADMIN); without it the test skips, and tests/daemon/storage_test.cpp's
// SampleWriterOnAFullDiskKeepsEveryCommittedBatch proves the writer's part with SQLite's
// page limit instead.
TEST(StorageFaults, DiskFullWhileRecording) {
  FaultDaemon daemon("diskfull");
  daemon.schedule = windowFarFromNow();
  TinyFilesystem tiny(daemon.stateDir, 4096);
  if (!tiny.mounted)
    GTEST_SKIP() << "cannot mount a 4 MiB tmpfs (" << tiny.error << "): needs root";
  ASSERT_NO_FATAL_FAILURE(startRecording(daemon));
  const fs::path filler = fs::path(daemon.stateDir) / "filler";
  ASSERT_GT(fillDisk(filler), 0);
  const int64_t beforeFull = Storage(daemon.database()).sampleCount(1);

  // The writer's next batches fail: the session must end by itself, closed and queued.
  const bool closed = waitForDb(daemon.database(), 20, [](Storage& s) {
    return s.session(1) && s.session(1)->state != SessionState::Recording;
  });
  ASSERT_TRUE(closed) << "the session keeps recording into a full disk\n" << daemon.log();
  ASSERT_TRUE(waitForState(daemon, "fault", 10)) << statusOf(daemon).dump() << daemon.log();
  EXPECT_TRUE(daemon.ledSeen("fault")) << daemon.leds();
  const nlohmann::json status = statusOf(daemon);
  const std::string fault = status.value("fault", "");
  EXPECT_EQ(fault.rfind("storage full: ", 0), 0u) << status.dump();
  EXPECT_NE(fault.find("database or disk is full"), std::string::npos) << status.dump();
  EXPECT_TRUE(status.contains("session") && status["session"].is_null()) << status.dump();
  {
    Storage storage(daemon.database());
    EXPECT_EQ(storage.integrityCheck(), "ok");
    const auto session = storage.session(1);
    ASSERT_TRUE(session.has_value());
    EXPECT_EQ(session->state, SessionState::Queued);
    EXPECT_EQ(session->endReason, EndReason::StorageFull);
    EXPECT_TRUE(session->cutShort);
    EXPECT_GE(session->sampleCount, beforeFull) << "committed samples were lost";
    EXPECT_GT(session->duration_s, 0.5);
    const auto job = storage.jobForSession(1);
    ASSERT_TRUE(job.has_value());
    EXPECT_EQ(job->state, JobState::Queued);
  }
  // Refused while the disk is full: the button and the API (409 with the reason).
  daemon.press();
  const auto start = daemon.get("/api/v1/sessions/start", true);
  EXPECT_EQ(start.first, 409) << start.second;
  EXPECT_NE(start.second.find("storage full"), std::string::npos) << start.second;
  // ... and it stays so past the space probe's 2 s period: the room the reserve gave back
  // is not mistaken for space returned.
  EXPECT_FALSE(waitForState(daemon, "idle", 4.5)) << daemon.log();
  EXPECT_FALSE(Storage(daemon.database()).session(2).has_value()) << daemon.log();

  // Space returns: the box goes idle by itself and records again.
  ASSERT_NO_FATAL_FAILURE(expectRecordingOnceSpaceReturns(daemon, filler));
  Storage storage(daemon.database());
  EXPECT_EQ(storage.integrityCheck(), "ok");
  EXPECT_GE(storage.sampleCount(1), beforeFull);
}

// Expectation: the disk filled while armcapd was down. It starts all the same, in fault
// "storage full: ..." (the reserve an earlier run left gives the room to open the database),
// refuses sessions, and records once space returns; nothing stored before is lost.
TEST(StorageFaults, DiskFullAtStartWaitsInFaultUntilSpaceReturns) {
  FaultDaemon daemon("fullatstart");
  daemon.schedule = windowFarFromNow();
  TinyFilesystem tiny(daemon.stateDir, 4096);
  if (!tiny.mounted)
    GTEST_SKIP() << "cannot mount a 4 MiB tmpfs (" << tiny.error << "): needs root";
  // An earlier run: one session recorded, then a clean stop (its reserve stays).
  ASSERT_NO_FATAL_FAILURE(startRecording(daemon));
  ASSERT_EQ(daemon.terminate(), 0) << daemon.log();
  const int64_t kept = Storage(daemon.database()).sampleCount(1);
  ASSERT_TRUE(fs::exists(fs::path(daemon.stateDir) / "armcap.reserve"));

  const fs::path filler = fs::path(daemon.stateDir) / "filler";
  ASSERT_GT(fillDisk(filler), 0);
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  ASSERT_TRUE(waitForState(daemon, "fault", 10)) << statusOf(daemon).dump() << daemon.log();
  const std::string fault = statusOf(daemon).value("fault", "");
  EXPECT_EQ(fault.rfind("storage full: ", 0), 0u) << fault << "\n" << daemon.log();
  const auto start = daemon.get("/api/v1/sessions/start", true);
  EXPECT_EQ(start.first, 409) << start.second;

  ASSERT_NO_FATAL_FAILURE(expectRecordingOnceSpaceReturns(daemon, filler));
  Storage storage(daemon.database());
  EXPECT_EQ(storage.integrityCheck(), "ok");
  EXPECT_EQ(storage.sampleCount(1), kept);
}
