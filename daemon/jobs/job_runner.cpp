// The job thread: claims queued jobs from SQLite and runs the trajectory stage on them.
#include <armcap/daemon/job_runner.h>

#include <armcap/daemon/event_loop.h>

#include <sched.h>
#include <sys/resource.h>
#include <time.h>

#include <chrono>
#include <exception>

namespace armcap::daemon {

bool mayStartJob(const ScheduleWindow& window, int minuteOfDay, bool recording) {
  return !recording && window.contains(minuteOfDay);
}

int localMinuteOfDay() {
  const time_t now = time(nullptr);
  tm parts{};
  localtime_r(&now, &parts);
  return parts.tm_hour * 60 + parts.tm_min;
}

namespace {
// Nice 19 and SCHED_IDLE for the calling thread only (Linux: both apply per thread), so the
// IK never takes CPU the capture thread wants. Failure is harmless: the job just runs.
void lowerThisThreadsPriority() {
  sched_param none{};
  sched_setscheduler(0, SCHED_IDLE, &none);
  setpriority(PRIO_PROCESS, 0, 19);
}
}  // namespace

JobRunner::JobRunner(const std::string& databasePath, JobRunnerSettings settings,
                     JobProcessor processor, StartedFn onStarted, FinishedFn onFinished)
    : storage_(databasePath),
      processor_(std::move(processor)),
      onStarted_(std::move(onStarted)),
      onFinished_(std::move(onFinished)),
      settings_(settings) {
  heartbeat_s_ = monotonicSeconds();
  thread_ = std::thread([this] { run(); });
}

JobRunner::~JobRunner() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  cancel_ = true;
  wake_.notify_all();
  thread_.join();
}

bool JobRunner::tick(int minuteOfDay, bool recording) {
  recording_ = recording;
  std::lock_guard<std::mutex> lock(mutex_);
  if (busy_ || !mayStartJob(settings_.window, minuteOfDay, recording)) return false;
  lookForWork_ = true;
  wake_.notify_one();
  return true;
}

void JobRunner::setRecording(bool recording) { recording_ = recording; }

void JobRunner::cancel() {
  if (busy_) cancel_ = true;
}

void JobRunner::setSettings(const JobRunnerSettings& settings) {
  std::lock_guard<std::mutex> lock(mutex_);
  settings_ = settings;
}

bool JobRunner::healthy(double now_s) const {
  if (busy_) {
    std::lock_guard<std::mutex> lock(mutex_);
    return now_s - jobStarted_s_.load() < settings_.maxJobDuration_s;
  }
  return now_s - heartbeat_s_.load() < 5.0;  // the idle thread beats every second
}

void JobRunner::run() {
  // settings_ under the lock: setSettings() (a SIGHUP reload) may run while we start.
  std::unique_lock<std::mutex> lock(mutex_);
  if (settings_.lowPriority) lowerThisThreadsPriority();
  while (!stopping_) {
    wake_.wait_for(lock, std::chrono::seconds(1), [&] { return stopping_ || lookForWork_; });
    heartbeat_s_ = monotonicSeconds();
    if (stopping_) break;
    if (!lookForWork_) continue;
    lookForWork_ = false;
    const int maxTries = settings_.maxTries;
    lock.unlock();

    // The loop's decision was taken a moment ago: re-check that nothing started recording.
    std::optional<JobInfo> job;
    if (!recording_) {
      try {
        job = storage_.claimNextJob();
      } catch (const StorageError&) {
        job.reset();  // the database is busy or broken; the next tick tries again
      }
    }
    if (job) {
      // cancel_ cleared before busy_ is seen: a cancel() in between is kept, not overwritten.
      cancel_ = false;
      busy_ = true;
      jobStarted_s_ = monotonicSeconds();
      if (onStarted_) onStarted_(*job);
      JobOutcome outcome;
      try {
        const std::optional<SessionInfo> session = storage_.session(job->sessionId);
        if (!session) throw std::runtime_error("session was deleted");
        outcome = processor_(*session, storage_.samples(job->sessionId), cancel_);
      } catch (const std::exception& e) {
        outcome = JobOutcome{};
        outcome.error = e.what();
        if (outcome.error.empty()) outcome.error = "processing failed";
      }
      const bool cancelled = cancel_.load();
      try {
        if (cancelled) {
          storage_.requeueJob(job->id);
        } else {
          if (outcome.succeeded) storage_.storeResult(job->sessionId, outcome.result);
          storage_.finishJob(job->id, outcome.succeeded, outcome.error, maxTries);
        }
      } catch (const StorageError& e) {
        outcome.succeeded = false;
        outcome.error = e.what();  // the job stays Running: recovery requeues it at restart
      }
      if (auto updated = storage_.job(job->id)) job = updated;
      busy_ = false;
      ++finished_;
      if (onFinished_) onFinished_(*job, outcome, cancelled);
      heartbeat_s_ = monotonicSeconds();
    }
    lock.lock();
  }
}

}  // namespace armcap::daemon
