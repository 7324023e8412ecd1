// Tests of the job thread: window logic, one job at a time, retries, cancel, restart.
#include <armcap/daemon/event_loop.h>
#include <armcap/daemon/job_runner.h>

#include <gtest/gtest.h>

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <thread>

using namespace armcap::daemon;
namespace fs = std::filesystem;

namespace {

class JobRunnerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("armcap-jobs-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    settings_.window = parseScheduleWindow("immediate");
    settings_.maxTries = 2;
    settings_.lowPriority = false;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string db() const { return (dir_ / "armcap.db").string(); }

  int64_t queuedSession(Storage& storage) {
    const int64_t id = storage.createSession(0, "sim", 1.7e9);
    SampleRow row;
    row.frameNumber = 1;
    storage.insertSamples(id, {row});
    storage.finishSession(id, EndReason::Button, false);
    storage.enqueueJob(id);
    return id;
  }

  // Ticks (as the loop does every second, faster here) until pred or ~5 s.
  template <typename Pred>
  bool tickUntil(JobRunner& runner, Pred pred, bool recording = false) {
    for (int i = 0; i < 250; ++i) {
      if (pred()) return true;
      runner.tick(12 * 60, recording);
      ::usleep(20000);
    }
    return pred();
  }

  fs::path dir_;
  JobRunnerSettings settings_;
};

JobOutcome succeed(const SessionInfo&, const std::vector<SampleRow>& samples,
                   const std::atomic<bool>&) {
  JobOutcome outcome;
  outcome.succeeded = true;
  outcome.result.angles.push_back({0.0, {1, 2, 3, static_cast<double>(samples.size())}});
  outcome.result.reportJson = "{}";
  return outcome;
}

}  // namespace

TEST(JobWindow, InsideWindowAndNeverWhileRecording) {
  const ScheduleWindow night = parseScheduleWindow("01:00-05:00");
  EXPECT_TRUE(mayStartJob(night, 2 * 60, false));
  EXPECT_FALSE(mayStartJob(night, 2 * 60, true));
  EXPECT_FALSE(mayStartJob(night, 12 * 60, false));
  EXPECT_TRUE(mayStartJob(parseScheduleWindow("immediate"), 12 * 60, false));
  EXPECT_FALSE(mayStartJob(parseScheduleWindow("immediate"), 12 * 60, true));
  const int minute = localMinuteOfDay();
  EXPECT_GE(minute, 0);
  EXPECT_LT(minute, 1440);
}

TEST_F(JobRunnerTest, RunsQueuedJobAndStoresTheResult) {
  Storage storage(db());
  const int64_t session = queuedSession(storage);
  std::atomic<int> started{0};
  JobRunner runner(
      db(), settings_, succeed, [&](const JobInfo&) { ++started; }, nullptr);
  ASSERT_TRUE(tickUntil(runner, [&] { return runner.finishedCount() == 1; }));
  EXPECT_EQ(started.load(), 1);
  EXPECT_EQ(storage.session(session)->state, SessionState::Done);
  ASSERT_EQ(storage.angles(session).size(), 1u);
  EXPECT_DOUBLE_EQ(storage.angles(session)[0].anglesDeg[3], 1.0);  // one stored sample
  EXPECT_EQ(storage.queueLength(), 0);
}

TEST_F(JobRunnerTest, OutsideTheWindowNothingRuns) {
  Storage storage(db());
  queuedSession(storage);
  settings_.window = parseScheduleWindow("01:00-05:00");
  JobRunner runner(db(), settings_, succeed, nullptr, nullptr);
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(runner.tick(12 * 60, false));
  EXPECT_FALSE(runner.tick(3 * 60, true));  // inside, but recording
  ::usleep(100000);
  EXPECT_EQ(runner.finishedCount(), 0);
  // The wall clock jumps into the window: the very next tick decides afresh.
  EXPECT_TRUE(runner.tick(3 * 60, false));
  ASSERT_TRUE(tickUntil(runner, [&] { return runner.finishedCount() == 1; }));
}

TEST_F(JobRunnerTest, FailingJobIsRetriedThenFailedWithItsReason) {
  Storage storage(db());
  const int64_t session = queuedSession(storage);
  std::atomic<int> calls{0};
  JobRunner runner(
      db(), settings_,
      [&](const SessionInfo&, const std::vector<SampleRow>&,
          const std::atomic<bool>&) -> JobOutcome {
        ++calls;
        throw std::runtime_error("IK infeasible at sample 12");
      },
      nullptr, nullptr);
  ASSERT_TRUE(tickUntil(runner, [&] { return runner.finishedCount() == 2; }));
  ::usleep(100000);
  for (int i = 0; i < 5; ++i) runner.tick(12 * 60, false);
  ::usleep(100000);
  EXPECT_EQ(calls.load(), 2);  // max_tries
  EXPECT_EQ(storage.session(session)->state, SessionState::Failed);
  EXPECT_EQ(storage.session(session)->error, "IK infeasible at sample 12");
}

TEST_F(JobRunnerTest, CancelledJobIsRequeuedWithoutUsingATry) {
  Storage storage(db());
  const int64_t session = queuedSession(storage);
  std::atomic<bool> inside{false};
  std::atomic<int> calls{0};
  JobRunner runner(
      db(), settings_,
      [&](const SessionInfo& s, const std::vector<SampleRow>& rows,
          const std::atomic<bool>& cancel) {
        ++calls;
        inside = true;
        while (calls == 1 && !cancel) ::usleep(1000);
        return succeed(s, rows, cancel);
      },
      nullptr, nullptr);
  ASSERT_TRUE(tickUntil(runner, [&] { return inside.load(); }));
  EXPECT_TRUE(runner.busy());
  runner.setRecording(true);
  runner.cancel();
  for (int i = 0; i < 100 && runner.busy(); ++i) ::usleep(10000);
  EXPECT_EQ(storage.session(session)->state, SessionState::Queued);
  EXPECT_EQ(storage.jobForSession(session)->tries, 0);
  // Nothing starts while recording; afterwards it completes.
  EXPECT_FALSE(runner.tick(12 * 60, true));
  ASSERT_TRUE(
      tickUntil(runner, [&] { return storage.session(session)->state == SessionState::Done; }));
  EXPECT_EQ(calls.load(), 2);
}

TEST_F(JobRunnerTest, OneJobAtATime) {
  Storage storage(db());
  for (int i = 0; i < 3; ++i) queuedSession(storage);
  std::atomic<int> running{0};
  std::atomic<int> maxRunning{0};
  JobRunner runner(
      db(), settings_,
      [&](const SessionInfo& s, const std::vector<SampleRow>& rows, const std::atomic<bool>& c) {
        const int now = ++running;
        if (now > maxRunning) maxRunning = now;
        ::usleep(30000);
        --running;
        return succeed(s, rows, c);
      },
      nullptr, nullptr);
  ASSERT_TRUE(tickUntil(runner, [&] { return runner.finishedCount() == 3; }));
  EXPECT_EQ(maxRunning.load(), 1);
  EXPECT_EQ(storage.queueLength(), 0);
}

// A SIGHUP reload can reach setSettings() while the job thread is still starting; the new
// window must hold from the next tick. The thread used to read settings_ before taking the
// lock: a data race when setSettings() won (TSan reports it under tests/sanitize.sh tsan
// only in that interleaving, so this test checks the behaviour, not the race).
TEST_F(JobRunnerTest, SettingsChangedWhileTheThreadStartsApplyAtTheNextTick) {
  Storage storage(db());
  queuedSession(storage);
  JobRunner runner(db(), settings_, succeed, nullptr, nullptr);
  JobRunnerSettings night = settings_;
  night.window = parseScheduleWindow("01:00-05:00");
  runner.setSettings(night);
  EXPECT_FALSE(runner.tick(12 * 60, false));  // noon: outside the new window
  ::usleep(100000);
  EXPECT_EQ(runner.finishedCount(), 0);
  EXPECT_TRUE(runner.tick(3 * 60, false));
  ASSERT_TRUE(tickUntil(runner, [&] { return runner.finishedCount() == 1; }));
}

TEST_F(JobRunnerTest, WatchdogHealthFollowsProgress) {
  JobRunner runner(db(), settings_, succeed, nullptr, nullptr);
  const double now = armcap::daemon::monotonicSeconds();
  EXPECT_TRUE(runner.healthy(now));
  EXPECT_FALSE(runner.healthy(now + 60));  // no heartbeat for a minute = stuck
}
