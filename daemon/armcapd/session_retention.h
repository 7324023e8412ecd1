// Internal to armcapd: retention, the thread that removes a session's samples and files once
// the clinic hub has confirmed it holds them and the session is older than [storage]
// retention_days (daemon/daemon.md "Retention").
#pragma once

#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>

namespace armcap::daemon {

class SessionRetention {
 public:
  /// retentionDays 0: start() does nothing, nothing is ever removed.
  SessionRetention(std::string databasePath, std::string recordingsDir, double retentionDays);
  ~SessionRetention();  ///< stop()s
  SessionRetention(const SessionRetention&) = delete;
  SessionRetention& operator=(const SessionRetention&) = delete;

  /// A pass at once, then one every hour and after each wake(), on a thread of its own: the
  /// kept images' removal can take seconds, which the event loop must not wait for.
  void start();
  /// Any thread: a pass soon (the hub just acknowledged sessions).
  void wake();
  /// Ends the thread between two sessions. Idempotent.
  void stop();

 private:
  void run();
  void pass(bool acknowledged);

  std::string databasePath_;
  std::string recordingsDir_;
  double retentionDays_;
  std::mutex mutex_;
  std::condition_variable changed_;
  bool woken_ = false;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace armcap::daemon
