// sd_notify(3) without libsystemd: one AF_UNIX datagram per message to NOTIFY_SOCKET.
#include <armcap/daemon/notify.h>

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstddef>
#include <cstdlib>
#include <cstring>

namespace armcap::daemon {

Notifier::Notifier() {
  const char* socketPath = std::getenv("NOTIFY_SOCKET");
  if (socketPath && *socketPath) connectTo(socketPath);
  // WATCHDOG_USEC applies to us only when WATCHDOG_PID is absent or names this process.
  const char* usec = std::getenv("WATCHDOG_USEC");
  const char* pid = std::getenv("WATCHDOG_PID");
  const bool forUs = !pid || std::strtol(pid, nullptr, 10) == static_cast<long>(::getpid());
  if (usec && forUs) watchdogInterval_s_ = std::strtod(usec, nullptr) * 1e-6;
}

Notifier::Notifier(std::string socketPath, double watchdogInterval_s)
    : watchdogInterval_s_(watchdogInterval_s) {
  if (!socketPath.empty()) connectTo(socketPath);
}

Notifier::~Notifier() {
  if (fd_ >= 0) ::close(fd_);
}

void Notifier::connectTo(const std::string& socketPath) {
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  // "@name" is the abstract namespace: a leading NUL byte instead of '@', no terminator.
  if (socketPath.size() >= sizeof address.sun_path) return;
  if (socketPath[0] != '/' && socketPath[0] != '@') return;
  std::memcpy(address.sun_path, socketPath.data(), socketPath.size());
  if (socketPath[0] == '@') address.sun_path[0] = '\0';
  const socklen_t length = static_cast<socklen_t>(
      offsetof(sockaddr_un, sun_path) + socketPath.size() + (socketPath[0] == '@' ? 0 : 1));
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return;
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&address), length) != 0) {
    ::close(fd);
    return;
  }
  fd_ = fd;
}

bool Notifier::send(const std::string& assignments) {
  if (fd_ < 0) return false;
  // MSG_DONTWAIT: the event loop must never wait on the service manager. A reader that does
  // not keep up (net.unix.max_dgram_qlen, 10 by default) loses this datagram instead of
  // blocking SIGTERM and the LEDs (found by faults_camera_test: armcapd ignored SIGTERM once
  // ten WATCHDOG=1 sat unread).
  return ::send(fd_, assignments.data(), assignments.size(), MSG_NOSIGNAL | MSG_DONTWAIT) ==
         static_cast<ssize_t>(assignments.size());
}

}  // namespace armcap::daemon
