// The epoll reactor behind EventLoop: signalfd, timerfd and an eventfd for posted commands.
#include <armcap/daemon/event_loop.h>

#include <signal.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <deque>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <system_error>

namespace armcap::daemon {

double monotonicSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct EventLoop::Impl {
  int epollFd = -1;
  int wakeFd = -1;    // eventfd: post() and stop() write to it
  int signalFd = -1;  // one signalfd for every signal added
  sigset_t signals{};
  std::map<int, Callback> fdCallbacks;  // by fd
  std::map<int, Callback> signalCallbacks;
  std::map<TimerId, int> timerFds;  // id -> timerfd (the id is the fd)
  std::map<int, bool> timerPeriodic;

  std::mutex postMutex;
  std::deque<Callback> posted;
  std::atomic<bool> stopRequested{false};

  void watch(int fd) {
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.fd = fd;
    if (epoll_ctl(epollFd, EPOLL_CTL_ADD, fd, &ev) != 0)
      throw std::system_error(errno, std::generic_category(), "epoll_ctl ADD");
  }

  void wake() {
    const uint64_t one = 1;
    [[maybe_unused]] ssize_t n = ::write(wakeFd, &one, sizeof one);
  }

  void runPosted() {
    uint64_t count = 0;
    [[maybe_unused]] ssize_t n = ::read(wakeFd, &count, sizeof count);
    std::deque<Callback> batch;
    {
      std::lock_guard<std::mutex> lock(postMutex);
      batch.swap(posted);
    }
    for (Callback& fn : batch) {
      if (stopRequested) break;
      fn();
    }
  }

  void runSignals() {
    signalfd_siginfo info{};
    while (::read(signalFd, &info, sizeof info) == static_cast<ssize_t>(sizeof info)) {
      auto it = signalCallbacks.find(static_cast<int>(info.ssi_signo));
      if (it != signalCallbacks.end()) it->second();
    }
  }
};

EventLoop::EventLoop() : impl_(std::make_unique<Impl>()) {
  impl_->epollFd = epoll_create1(EPOLL_CLOEXEC);
  impl_->wakeFd = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (impl_->epollFd < 0 || impl_->wakeFd < 0)
    throw std::system_error(errno, std::generic_category(), "event loop");
  impl_->watch(impl_->wakeFd);
  sigemptyset(&impl_->signals);
}

EventLoop::~EventLoop() {
  for (auto& [id, fd] : impl_->timerFds) ::close(fd);
  if (impl_->signalFd >= 0) ::close(impl_->signalFd);
  ::close(impl_->wakeFd);
  ::close(impl_->epollFd);
}

void EventLoop::addReadable(int fd, Callback onReadable) {
  impl_->watch(fd);
  impl_->fdCallbacks[fd] = std::move(onReadable);
}

void EventLoop::removeFd(int fd) {
  if (impl_->fdCallbacks.erase(fd)) epoll_ctl(impl_->epollFd, EPOLL_CTL_DEL, fd, nullptr);
}

void EventLoop::addSignal(int signo, Callback onSignal) {
  sigaddset(&impl_->signals, signo);
  // Blocked in every thread started afterwards, so only the signalfd sees it.
  pthread_sigmask(SIG_BLOCK, &impl_->signals, nullptr);
  const bool first = impl_->signalFd < 0;
  impl_->signalFd = signalfd(impl_->signalFd, &impl_->signals, SFD_CLOEXEC | SFD_NONBLOCK);
  if (impl_->signalFd < 0) throw std::system_error(errno, std::generic_category(), "signalfd");
  if (first) impl_->watch(impl_->signalFd);
  impl_->signalCallbacks[signo] = std::move(onSignal);
}

EventLoop::TimerId EventLoop::addTimer(double interval_s, bool periodic, Callback onTimer) {
  if (!(interval_s > 0)) throw std::invalid_argument("EventLoop::addTimer: interval_s must be > 0");
  const int fd = timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC | TFD_NONBLOCK);
  if (fd < 0) throw std::system_error(errno, std::generic_category(), "timerfd_create");
  itimerspec spec{};
  spec.it_value.tv_sec = static_cast<time_t>(interval_s);
  spec.it_value.tv_nsec = static_cast<long>(std::fmod(interval_s, 1.0) * 1e9);
  if (spec.it_value.tv_sec == 0 && spec.it_value.tv_nsec == 0) spec.it_value.tv_nsec = 1;
  if (periodic) spec.it_interval = spec.it_value;
  timerfd_settime(fd, 0, &spec, nullptr);
  impl_->timerFds[fd] = fd;
  impl_->timerPeriodic[fd] = periodic;
  impl_->watch(fd);
  impl_->fdCallbacks[fd] = [this, fd, periodic, cb = std::move(onTimer)]() {
    uint64_t expirations = 0;
    [[maybe_unused]] ssize_t n = ::read(fd, &expirations, sizeof expirations);
    Callback keep = cb;  // removeTimer() below destroys the lambda holding cb
    if (!periodic) removeTimer(fd);
    keep();
  };
  return fd;
}

void EventLoop::removeTimer(TimerId id) {
  auto it = impl_->timerFds.find(id);
  if (it == impl_->timerFds.end()) return;
  epoll_ctl(impl_->epollFd, EPOLL_CTL_DEL, it->second, nullptr);
  ::close(it->second);
  impl_->timerFds.erase(it);
  impl_->timerPeriodic.erase(id);
  // run() holds a copy of the callback being executed, so erasing it here is safe.
  impl_->fdCallbacks.erase(id);
}

void EventLoop::post(Callback fn) {
  {
    std::lock_guard<std::mutex> lock(impl_->postMutex);
    impl_->posted.push_back(std::move(fn));
  }
  impl_->wake();
}

void EventLoop::stop() {
  impl_->stopRequested = true;
  impl_->wake();
}

int EventLoop::run() {
  impl_->stopRequested = false;
  epoll_event events[16];
  while (!impl_->stopRequested) {
    const int n = epoll_wait(impl_->epollFd, events, 16, -1);
    if (n < 0) {
      if (errno == EINTR) continue;
      return -1;
    }
    for (int i = 0; i < n && !impl_->stopRequested; ++i) {
      const int fd = events[i].data.fd;
      if (fd == impl_->wakeFd) {
        impl_->runPosted();
      } else if (fd == impl_->signalFd) {
        impl_->runSignals();
      } else {
        auto it = impl_->fdCallbacks.find(fd);
        if (it == impl_->fdCallbacks.end()) continue;  // removed by an earlier callback
        Callback keep = it->second;                    // the callback may remove itself
        keep();
      }
    }
  }
  return 0;
}

}  // namespace armcap::daemon
