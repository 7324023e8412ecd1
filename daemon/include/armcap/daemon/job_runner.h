// The nightly queue's worker: one job at a time, at idle priority, inside the schedule window.
#pragma once

#include <armcap/daemon/config.h>
#include <armcap/daemon/storage.h>

#include <atomic>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace armcap::daemon {

/// What processing one session gave.
struct JobOutcome {
  bool succeeded = false;
  std::string error;     ///< why not (stored with the job and the session)
  SessionResult result;  ///< stored when succeeded
};

/// The work itself: the trajectory stage (resample, gap fill, filter, constrained IK) on the
/// stored samples. Runs on the job thread. It should return early when cancel becomes true
/// (a recording started); whatever it returns then is discarded and the job requeued.
/// An exception counts as a failure with its what().
using JobProcessor =
    std::function<JobOutcome(const SessionInfo& session, const std::vector<SampleRow>& samples,
                             const std::atomic<bool>& cancel)>;

/// Whether a queued job may start now: inside the window (local wall time, computed afresh
/// at every tick so that a clock jump only moves the next decision) and nothing recording.
bool mayStartJob(const ScheduleWindow& window, int localMinuteOfDay, bool recording);

/// Minute of the day in local time, now (the one wall-clock read of the scheduler).
int localMinuteOfDay();

struct JobRunnerSettings {
  ScheduleWindow window;           ///< [jobs] schedule
  int maxTries = 3;                ///< [jobs] max_tries
  double maxJobDuration_s = 3600;  ///< [jobs] max_job_duration_s: longer = stuck (watchdog)
  bool lowPriority = true;         ///< nice 19 and SCHED_IDLE on the job thread
};

/// Owns the job thread and a Storage connection of its own.
///
/// Threads: tick(), cancel(), setSettings(), healthy(), busy() from the event loop (or any
/// thread); onStarted / onFinished run on the job thread (the daemon posts them to its loop).
class JobRunner {
 public:
  using StartedFn = std::function<void(const JobInfo&)>;
  using FinishedFn = std::function<void(const JobInfo&, const JobOutcome&, bool cancelled)>;

  JobRunner(const std::string& databasePath, JobRunnerSettings settings, JobProcessor processor,
            StartedFn onStarted, FinishedFn onFinished);
  /// Cancels a running job (requeued) and joins the thread.
  ~JobRunner();
  JobRunner(const JobRunner&) = delete;
  JobRunner& operator=(const JobRunner&) = delete;

  /// Called every second by the loop: starts the next queued job when allowed and idle.
  /// Returns true when it asked the job thread to look for work.
  bool tick(int localMinuteOfDay, bool recording);
  /// Tells the job thread that a recording started (no new job) or stopped.
  void setRecording(bool recording);
  /// Asks the running job to give up; it is requeued with its try refunded.
  void cancel();
  void setSettings(const JobRunnerSettings& settings);
  /// True while a job runs.
  bool busy() const { return busy_.load(); }
  /// The job thread makes progress: alive within the last few seconds, or running a job
  /// for less than maxJobDuration_s. The daemon feeds the systemd watchdog only then.
  bool healthy(double now_s) const;
  /// Jobs finished (done, failed or cancelled) since start; for tests and status.
  int finishedCount() const { return finished_.load(); }

 private:
  void run();

  Storage storage_;
  JobProcessor processor_;
  StartedFn onStarted_;
  FinishedFn onFinished_;

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  JobRunnerSettings settings_;
  bool lookForWork_ = false;
  bool stopping_ = false;

  std::atomic<bool> recording_{false};
  std::atomic<bool> cancel_{false};
  std::atomic<bool> busy_{false};
  std::atomic<double> heartbeat_s_{0};
  std::atomic<double> jobStarted_s_{0};
  std::atomic<int> finished_{0};
  std::thread thread_;
};

}  // namespace armcap::daemon
