// The systemd notify protocol (sd_notify(3)) spoken directly over NOTIFY_SOCKET.
#pragma once

#include <string>

namespace armcap::daemon {

/// Sends READY=1, STATUS=..., WATCHDOG=1 and STOPPING=1 datagrams to the socket systemd
/// names in NOTIFY_SOCKET (a path, or "@name" for the abstract namespace). Without
/// NOTIFY_SOCKET every call is a no-op that returns false, so the daemon runs the same by
/// hand and under systemd. Thread-safe (one datagram per call).
class Notifier {
 public:
  /// Reads NOTIFY_SOCKET, WATCHDOG_USEC and WATCHDOG_PID from the environment.
  Notifier();
  /// Explicit socket and watchdog interval (tests); socketPath "" disables.
  Notifier(std::string socketPath, double watchdogInterval_s);
  ~Notifier();
  Notifier(const Notifier&) = delete;
  Notifier& operator=(const Notifier&) = delete;

  bool enabled() const { return fd_ >= 0; }
  /// The watchdog interval systemd asked for (WatchdogSec), seconds; 0 = no watchdog.
  double watchdogInterval_s() const { return watchdogInterval_s_; }

  /// Sends one datagram of newline-separated assignments; true when it was sent.
  bool send(const std::string& assignments);
  bool ready(const std::string& status) { return send("READY=1\nSTATUS=" + status); }
  bool status(const std::string& text) { return send("STATUS=" + text); }
  bool watchdog() { return send("WATCHDOG=1"); }
  bool stopping(const std::string& status) { return send("STOPPING=1\nSTATUS=" + status); }

 private:
  void connectTo(const std::string& socketPath);

  int fd_ = -1;
  double watchdogInterval_s_ = 0;
};

}  // namespace armcap::daemon
