// Tests of the event loop: posted commands from other threads, timers, fds and signals.
#include <armcap/daemon/event_loop.h>

#include <gtest/gtest.h>

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <thread>
#include <vector>

using armcap::daemon::EventLoop;

TEST(EventLoop, PostedCommandsRunOnTheLoopThreadInOrder) {
  EventLoop loop;
  std::vector<int> order;
  std::thread::id loopThread;
  std::thread poster([&] {
    for (int i = 0; i < 1000; ++i) loop.post([&, i] { order.push_back(i); });
    loop.post([&] {
      loopThread = std::this_thread::get_id();
      loop.stop();
    });
  });
  EXPECT_EQ(loop.run(), 0);
  poster.join();
  ASSERT_EQ(order.size(), 1000u);
  for (int i = 0; i < 1000; ++i) EXPECT_EQ(order[i], i);
  EXPECT_EQ(loopThread, std::this_thread::get_id());
}

TEST(EventLoop, PeriodicAndOneShotTimers) {
  EventLoop loop;
  int ticks = 0;
  int once = 0;
  const double start = armcap::daemon::monotonicSeconds();
  loop.addTimer(0.01, true, [&] { ++ticks; });
  loop.addTimer(0.005, false, [&] { ++once; });
  loop.addTimer(0.2, false, [&] { loop.stop(); });
  loop.run();
  const double elapsed = armcap::daemon::monotonicSeconds() - start;
  EXPECT_EQ(once, 1);
  EXPECT_GE(elapsed, 0.2);
  // 20 periods fit in 0.2 s; a loaded 2-core machine may starve us, so only "periodic"
  // (several) and "never more than the periods" are asserted.
  EXPECT_GE(ticks, 3);
  EXPECT_LE(ticks, 21);
}

TEST(EventLoop, RemovedTimerNeverFiresAgain) {
  EventLoop loop;
  int ticks = 0;
  EventLoop::TimerId id = 0;
  id = loop.addTimer(0.01, true, [&] {
    if (++ticks == 3) loop.removeTimer(id);
  });
  loop.addTimer(0.1, false, [&] { loop.stop(); });
  loop.run();
  EXPECT_EQ(ticks, 3);
}

TEST(EventLoop, ReadableFdAndSignal) {
  EventLoop loop;
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  std::string got;
  loop.addReadable(fds[0], [&] {
    char c;
    if (::read(fds[0], &c, 1) == 1) got += c;
    if (got == "ab") ::kill(::getpid(), SIGUSR1);
  });
  bool signalled = false;
  loop.addSignal(SIGUSR1, [&] {
    signalled = true;
    loop.stop();
  });
  ASSERT_EQ(::write(fds[1], "ab", 2), 2);
  loop.run();
  EXPECT_EQ(got, "ab");
  EXPECT_TRUE(signalled);
  loop.removeFd(fds[0]);
  ::close(fds[0]);
  ::close(fds[1]);
}

TEST(EventLoop, BadTimerIntervalIsAContractViolation) {
  EventLoop loop;
  EXPECT_THROW(loop.addTimer(0, true, [] {}), std::invalid_argument);
}
