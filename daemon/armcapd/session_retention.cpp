// Retention: what the clinic hub holds and is old enough leaves the kiosk's disk, the session
// row, its angles and measures stay (daemon/daemon.md "Retention").
#include "session_retention.h"

#include <armcap/daemon/api_recordings.h>
#include <armcap/daemon/log.h>
#include <armcap/daemon/storage.h>

#include <chrono>
#include <limits>
#include <memory>

namespace armcap::daemon {

namespace {

// Sessions age by days: an hourly look finds each within an hour of its time.
constexpr double kPassInterval_s = 3600;

double nowUnix_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace

SessionRetention::SessionRetention(std::string databasePath, std::string recordingsDir,
                                   double retentionDays)
    : databasePath_(std::move(databasePath)),
      recordingsDir_(std::move(recordingsDir)),
      retentionDays_(retentionDays) {}

SessionRetention::~SessionRetention() { stop(); }

void SessionRetention::start() {
  if (retentionDays_ <= 0 || thread_.joinable()) return;
  logInfo("retention: a done session's samples and files are removed once the hub holds them "
          "and it is older than %g days",
          retentionDays_);
  thread_ = std::thread([this] { run(); });
}

void SessionRetention::wake() {
  std::lock_guard<std::mutex> lock(mutex_);
  woken_ = true;
  changed_.notify_all();
}

void SessionRetention::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
    changed_.notify_all();
  }
  if (thread_.joinable()) thread_.join();
}

void SessionRetention::run() {
  for (bool woken = false;;) {
    pass(woken);
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait_for(lock, std::chrono::duration<double>(kPassInterval_s),
                      [this] { return woken_ || stopping_; });
    if (stopping_) return;
    woken = woken_;
    woken_ = false;
  }
}

// The images go first, then the rows (checked again in their transaction): a folder that
// cannot be removed keeps the session's samples for the next pass, and samples are never
// gone while their images stay. A pass the hub's acknowledgement asked for, or one that
// removed something, ends with one line of what it found.
void SessionRetention::pass(bool acknowledged) {
  try {
    Storage storage(databasePath_);
    const double now = nowUnix_s();
    const double startedBefore = now - retentionDays_ * 86400.0;
    int removed = 0, young = 0, kept = 0;
    for (const SessionInfo& s : storage.sessionsHeldByHub(std::numeric_limits<double>::infinity())) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (stopping_) return;
      }
      if (!(s.startedUnix_s < startedBefore)) {
        ++young;
        continue;
      }
      const long long id = static_cast<long long>(s.id);
      const RecordingRemoval images = removeSessionRecording(s.recordingPath, recordingsDir_);
      if (images.outcome == RecordingRemoval::Outcome::Outside ||
          images.outcome == RecordingRemoval::Outcome::Failed) {
        logWarning("retention: session %lld kept: its recording %s", id, images.error.c_str());
        ++kept;
        continue;
      }
      if (!storage.removeHeldSamples(s.id, startedBefore, now)) continue;  // changed meanwhile
      ++removed;
      logInfo("retention: session %lld (%s, started %s): %lld samples and its files removed, "
              "the hub holds them%s",
              id, s.uid.c_str(), s.startedAt.c_str(), static_cast<long long>(s.sampleCount),
              images.outcome == RecordingRemoval::Outcome::Removed ? " (its images too)" : "");
    }
    if (acknowledged || removed > 0)
      logInfo("retention: %d sessions removed; %d the hub holds are younger than %g days, %d "
              "could not be removed: kept",
              removed, young, retentionDays_, kept);
  } catch (const StorageError& e) {
    // A full disk or a busy database: the next pass tries again; the appliance's own use of
    // the database reports its state (the full-disk fault).
    logWarning("retention: %s; trying again in the next pass", e.what());
  }
}

}  // namespace armcap::daemon
