// Fault tests of the real armcapd's camera side (issue 9), injected through the simulated
// camera's control FIFO: frames stalling for seconds, the device vanishing and returning.
#include "fault_daemon.h"

#include <armcap/daemon/storage.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

using namespace armcap::daemon;
using namespace armcap::test;

namespace {

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// "state" of GET /api/v1/status ("" when the API does not answer).
std::string boxState(FaultDaemon& daemon) {
  const std::string body = daemon.get("/api/v1/status").second;
  const std::string key = "\"state\":\"";
  const size_t at = body.find(key);
  if (at == std::string::npos) return "";
  const size_t from = at + key.size();
  return body.substr(from, body.find('"', from) - from);
}

bool waitForState(FaultDaemon& daemon, const std::string& state, double timeout_s) {
  const auto start = std::chrono::steady_clock::now();
  while (secondsSince(start) < timeout_s) {
    if (boxState(daemon) == state) return true;
    pause_s(0.1);
  }
  return false;
}

// How often text occurs in the daemon's log.
int logCount(FaultDaemon& daemon, const std::string& text) {
  const std::string log = daemon.log();
  int count = 0;
  for (size_t at = log.find(text); at != std::string::npos; at = log.find(text, at + 1)) ++count;
  return count;
}

// Stored samples of a session (-1 while the database cannot be read).
int64_t storedSamples(FaultDaemon& daemon, int64_t session) {
  int64_t count = -1;
  waitForDb(daemon.database(), 2, [&](Storage& s) {
    count = s.sampleCount(session);
    return true;
  });
  return count;
}

// Polls status and LEDs while the box must stay recording, until session 1 has stored
// `samples` more samples (so that a command counted in frames has been used up however
// slowly a loaded machine delivers them; 30 s at most): the number of polls that saw
// anything else (state not recording, or the LEDs not ready=0 recording=1 fault=0).
int pollsNotRecording(FaultDaemon& daemon, int64_t samples, std::string& seen) {
  const auto start = std::chrono::steady_clock::now();
  const int64_t until = storedSamples(daemon, 1) + samples;
  int wrong = 0;
  while (secondsSince(start) < 30 && storedSamples(daemon, 1) < until) {
    const std::string state = boxState(daemon);
    const std::string leds = daemon.leds();
    if (state != "recording" || leds.find("ready=0 recording=1") == std::string::npos ||
        leds.find("fault=0") == std::string::npos) {
      ++wrong;
      seen = state + " / " + leds;
    }
    pause_s(0.1);
  }
  EXPECT_GE(storedSamples(daemon, 1), until) << "the session stopped storing samples";
  return wrong;
}

// Starts a session by the button on a daemon that is READY and waits for its first samples.
void startRecording(FaultDaemon& daemon, int64_t session) {
  ASSERT_TRUE(waitForState(daemon, "idle", 15)) << daemon.log();
  daemon.press();
  ASSERT_TRUE(waitForDb(daemon.database(), 10, [&](Storage& s) {
    return s.sampleCount(session) > 20;
  })) << daemon.log();
}

// On a READY daemon: records session 1 by the button while the commands go to the camera
// one after another, each followed by polls that must all see the box recording until
// `samples` more are stored (see pollsNotRecording), then stops it by the button and waits
// until it is queued.
void recordThrough(FaultDaemon& daemon, const std::vector<std::string>& commands, int64_t samples) {
  startRecording(daemon, 1);
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  for (const std::string& command : commands) {
    daemon.camera(command);
    std::string seen;
    EXPECT_EQ(pollsNotRecording(daemon, samples, seen), 0)
        << command << ": last seen " << seen << "\n"
        << daemon.log();
  }
  daemon.press();
  ASSERT_TRUE(waitForDb(daemon.database(), 10, [](Storage& s) {
    return s.session(1)->state == SessionState::Queued;
  })) << daemon.log();
}

// Frames the camera delivered between the session's first and last sample but the
// session did not store: the sum of the gaps in its frame numbers.
int64_t framesNotStored(const std::vector<SampleRow>& rows) {
  int64_t missing = 0;
  for (size_t i = 1; i < rows.size(); ++i)
    missing += rows[i].frameNumber - rows[i - 1].frameNumber - 1;
  return missing;
}

}  // namespace

// Expectation: `stall 5` while recording. No crash; within [camera] stall_timeout_s (2 s)
// plus a second the session is closed and kept (camera lost, cut short, queued) with every
// committed sample, the daemon reports fault (STATUS=fault, fault LED) instead of pretending
// to record, and when frames resume it reconnects and is idle. The watchdog keeps being fed:
// the capture thread is alive and handling the stall (a restart would not help); a capture
// thread that stops making progress is the next test.
TEST(CameraFaults, StallWhileRecordingCutsTheSessionAndRecovers) {
  FaultDaemon daemon("stall");
  daemon.schedule = windowFarFromNow();
  daemon.watchdogUsec = "1000000";  // WatchdogSec=1: pings every 0.5 s
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  daemon.press();
  ASSERT_TRUE(waitForDb(daemon.database(), 10, [](Storage& s) { return s.sampleCount(1) > 20; }))
      << daemon.log();
  const int64_t beforeStall = Storage(daemon.database()).sampleCount(1);
  const auto stalled = std::chrono::steady_clock::now();
  daemon.camera("stall 5");
  ASSERT_NE(daemon.waitNotify("STATUS=fault", 6), "") << daemon.log();
  const double detected_s = secondsSince(stalled);
  std::printf("stall detected after %.2f s\n", detected_s);
  EXPECT_LT(detected_s, 3.5);
  // The fault LED blinks for the rest of the stall: the sim reopens at once during a stall,
  // and a camera that opens but sends nothing is no longer taken for restored.
  EXPECT_TRUE(daemon.ledSeen("fault")) << daemon.leds();
  EXPECT_TRUE(daemon.running());
  {
    Storage storage(daemon.database());
    const SessionInfo info = *storage.session(1);
    EXPECT_EQ(info.state, SessionState::Queued);
    EXPECT_EQ(info.endReason, EndReason::CameraLost);
    EXPECT_TRUE(info.cutShort);
    EXPECT_GE(info.sampleCount, beforeStall);
  }
  EXPECT_NE(daemon.waitNotify("WATCHDOG=1", 1.5), "") << "a live daemon was left unfed";
  pause_s(4);  // the stall is over: idle again
  bool idle = false;
  for (int i = 0; i < 50 && !idle; ++i, pause_s(0.2))
    idle = daemon.get("/api/v1/status").second.find("\"state\":\"idle\"") != std::string::npos;
  EXPECT_TRUE(idle) << daemon.log();
  // Recording works again after the stall.
  daemon.press();
  EXPECT_TRUE(waitForDb(daemon.database(), 10, [](Storage& s) { return s.sampleCount(2) > 10; }))
      << daemon.log();
  EXPECT_EQ(daemon.terminate(), 0) << daemon.log();
}

// Expectation: `unplug` mid-session, then `replug`. The session is closed and kept (camera
// lost, cut short), the fault LED blinks and /api/v1/status says fault with the reason, a
// press is refused; after replug the daemon reconnects by itself (STATUS=idle, status idle)
// and a new session records. Twice in a row, to catch state left over from the first loss.
TEST(CameraFaults, UnplugAndReplugTwiceKeepsTheSessionsAndReconnects) {
  FaultDaemon daemon("unplug");
  daemon.schedule = windowFarFromNow();
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  for (int64_t session = 1; session <= 2; ++session) {
    daemon.press();
    ASSERT_TRUE(waitForDb(daemon.database(), 10, [&](Storage& s) {
      return s.sampleCount(session) > 20;
    })) << daemon.log();
    daemon.camera("unplug");
    ASSERT_NE(daemon.waitNotify("STATUS=fault", 5), "") << daemon.log();
    EXPECT_TRUE(daemon.ledSeen("fault")) << daemon.leds();
    const auto status = daemon.get("/api/v1/status");
    EXPECT_EQ(status.first, 200);
    EXPECT_NE(status.second.find("\"state\":\"fault\""), std::string::npos) << status.second;
    EXPECT_NE(status.second.find("unplugged"), std::string::npos) << status.second;
    {
      Storage storage(daemon.database());
      const SessionInfo info = *storage.session(session);
      EXPECT_EQ(info.state, SessionState::Queued);
      EXPECT_EQ(info.endReason, EndReason::CameraLost);
      EXPECT_TRUE(info.cutShort);
      EXPECT_GT(info.sampleCount, 20);
    }
    daemon.press();  // refused while the camera is gone
    pause_s(0.5);
    EXPECT_FALSE(Storage(daemon.database()).session(session + 1).has_value());
    daemon.camera("replug");
    ASSERT_NE(daemon.waitNotify("STATUS=idle", 10), "") << daemon.log();
    EXPECT_NE(daemon.get("/api/v1/status").second.find("\"state\":\"idle\""), std::string::npos);
  }
  Storage storage(daemon.database());
  EXPECT_EQ(storage.queueLength(), 2);
  EXPECT_EQ(storage.integrityCheck(), "ok");
  EXPECT_EQ(daemon.terminate(), 0) << daemon.log();
}

// Expectation: the watchdog is not fooled. `hang 9` wedges the capture thread inside read()
// (past its timeout, as a stuck driver would): once its heartbeat is 5 s old armcapd stops
// sending WATCHDOG=1 (systemd would restart it) and logs which thread stopped; when read()
// returns the pings resume and the session goes on.
TEST(CameraFaults, WedgedCaptureThreadStarvesTheWatchdog) {
  FaultDaemon daemon("hang");
  daemon.schedule = windowFarFromNow();
  daemon.watchdogUsec = "1000000";  // WatchdogSec=1: pings every 0.5 s
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  daemon.press();
  ASSERT_TRUE(waitForDb(daemon.database(), 10, [](Storage& s) { return s.sampleCount(1) > 10; }))
      << daemon.log();
  EXPECT_GE(daemon.countNotify("WATCHDOG=1", 1.2), 1);
  daemon.camera("hang 9");
  daemon.countNotify("WATCHDOG=1", 6.0);  // the heartbeat ages past 5 s
  EXPECT_EQ(daemon.countNotify("WATCHDOG=1", 2.0), 0) << "pings while capture is wedged";
  EXPECT_NE(daemon.log().find("watchdog not fed: capture thread stopped making progress"),
            std::string::npos)
      << daemon.log();
  EXPECT_TRUE(daemon.running());
  EXPECT_NE(daemon.waitNotify("WATCHDOG=1", 5), "") << "pings did not resume\n" << daemon.log();
  EXPECT_EQ(daemon.terminate(), 0) << daemon.log();
}

// Expectation: `stall 8` while idle, with stall_timeout_s 2 s: the stall is seen after about
// 2 s, then armcapd reopens at once, and each reopen stalls 2 s again (about three reconnect
// attempts within the stall). Caught before the fix: every reopen reported the camera up,
// so the box flipped fault -> idle -> fault every ~2 s. Now /api/v1/status says fault at
// every poll until frames resume, the stall is logged once (not once per reconnect), and the
// box is idle, with the fault LED dark, once frames come back.
TEST(CameraFaults, StallWhileIdleStaysAFaultAcrossReconnects) {
  FaultDaemon daemon("idlestall");
  daemon.schedule = windowFarFromNow();
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  ASSERT_TRUE(waitForState(daemon, "idle", 15)) << daemon.log();
  const int idleBefore = logCount(daemon, "-> idle"), faultBefore = logCount(daemon, "-> fault");
  const auto sent = std::chrono::steady_clock::now();
  daemon.camera("stall 8");
  ASSERT_TRUE(waitForState(daemon, "fault", 5)) << daemon.log();
  const double detected_s = secondsSince(sent);
  int polls = 0, notFault = 0;
  std::string seen;
  while (secondsSince(sent) < 7.0) {  // a second before the stall ends: a slow answer is safe
    const std::string state = boxState(daemon);
    ++polls;
    if (state != "fault") {
      ++notFault;
      seen = state;
    }
    pause_s(0.1);
  }
  std::printf("stall seen after %.2f s; %d polls, %d not fault\n", detected_s, polls, notFault);
  EXPECT_GT(polls, 10);  // ~5 s of polls at 0.1 s: ~45, fewer on a loaded machine
  EXPECT_EQ(notFault, 0) << "last seen: " << seen << "\n" << daemon.log();
  const std::string status = daemon.get("/api/v1/status").second;
  EXPECT_NE(status.find("camera stalled: no frame for 2.0 s"), std::string::npos) << status;
  ASSERT_TRUE(waitForState(daemon, "idle", 10)) << daemon.log();
  EXPECT_EQ(logCount(daemon, "camera stalled"), 1) << daemon.log();
  EXPECT_EQ(logCount(daemon, "-> idle"), idleBefore + 1) << daemon.log();  // not per reopen
  EXPECT_EQ(logCount(daemon, "-> fault"), faultBefore + 1) << daemon.log();
  pause_s(0.5);  // LEDs follow within a refresh
  EXPECT_NE(daemon.leds().find("ready=1"), std::string::npos) << daemon.leds();
  EXPECT_NE(daemon.leds().find("fault=0"), std::string::npos) << daemon.leds();
  EXPECT_EQ(daemon.terminate(), 0) << daemon.log();
}

// Expectation: `badsize 20` mid-session (about 0.7 s of frames at 30 Hz, less than
// stall_timeout_s; raised to 30 s here so that a machine rendering a few frames a second,
// ASan on loaded cores, still has these 20 pass inside it): no crash (the tracker used to throw out of the capture thread for such a frame), the 20
// frames are dropped and nothing else (the session's frame numbers have exactly 20 missing),
// the box stays recording with the recording LED on at every poll, and the session ends
// normally by the button, not cut short.
TEST(CameraFaults, AFewWrongSizeFramesAreDroppedAndTheSessionGoesOn) {
  FaultDaemon daemon("badsize");
  daemon.schedule = windowFarFromNow();
  daemon.cameraConfig = "stall_timeout_s = 30.0\n";
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  recordThrough(daemon, {"badsize 20"}, 60);  // the 20 come first, then ~2 s of good ones
  ASSERT_FALSE(HasFatalFailure());
  EXPECT_TRUE(daemon.running());
  Storage storage(daemon.database());
  const SessionInfo info = *storage.session(1);
  EXPECT_EQ(info.endReason, EndReason::Button);
  EXPECT_FALSE(info.cutShort);
  const std::vector<SampleRow> rows = storage.samples(1);
  EXPECT_GT(rows.size(), 80u);  // > 20 before the command, 60 after
  EXPECT_EQ(framesNotStored(rows), 20);
  EXPECT_EQ(logCount(daemon, "camera frames unusable"), 0) << daemon.log();
  // ... and counted where monitoring sees them.
  const auto metrics = daemon.get("/metrics");
  EXPECT_NE(metrics.second.find("\narmcap_frames_wrong_size_total 20\n"), std::string::npos)
      << metrics.second;
  EXPECT_EQ(daemon.terminate(), 0) << daemon.log();
}

// Expectation: `garbage 15` (random depth) then `garbage 15 saturated` (0xFFFF) mid-session:
// those 30 frames are stored with their markers' image positions and no 3D position, never
// with a position metres away: every stored position of the session lies within 0.5-3 m of
// the camera (the simulated subject sits at 1.5 m; random depth lifted by the median
// fallback lands anywhere in 0.3-8 m). The box stays recording, the session is not cut
// (stall_timeout_s 30 s: 15 unusable frames stay inside it however slowly they render).
TEST(CameraFaults, GarbageDepthGivesMissingPositionsNotWrongOnes) {
  FaultDaemon daemon("garbage");
  daemon.schedule = windowFarFromNow();
  daemon.cameraConfig = "stall_timeout_s = 30.0\n";
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  // 30 samples after each command: its 15 garbage frames are stored, then 15 good ones, so
  // the second command never cuts the first one's count short.
  recordThrough(daemon, {"garbage 15", "garbage 15 saturated"}, 30);
  ASSERT_FALSE(HasFatalFailure());
  Storage storage(daemon.database());
  EXPECT_FALSE(storage.session(1)->cutShort);
  const std::vector<SampleRow> rows = storage.samples(1);
  int located = 0, positions = 0, outOfRange = 0, seenWithout3d = 0, locatedWithout3d = 0;
  for (const SampleRow& row : rows) {
    int inImage = 0, in3d = 0;
    for (const MarkerObservation& m : row.markers) {
      if (!std::isnan(m.u_px)) ++inImage;
      if (std::isnan(m.position_m.z)) continue;
      ++in3d;
      const double range_m =
          std::sqrt(m.position_m.x * m.position_m.x + m.position_m.y * m.position_m.y +
                    m.position_m.z * m.position_m.z);
      if (range_m < 0.5 || range_m > 3.0) ++outOfRange;
    }
    located += inImage;
    positions += in3d;
    if (inImage > 0 && in3d == 0) {
      ++seenWithout3d;
      locatedWithout3d += inImage;
    }
  }
  std::printf("%zu samples: %d markers located, %d with 3D, %d samples located but none in 3D\n",
              rows.size(), located, positions, seenWithout3d);
  EXPECT_EQ(outOfRange, 0);
  // The 30 garbage frames (measured: exactly 30 in five runs; a clean frame with markers
  // located and not one of them lifted did not occur, a garbage frame with no marker located
  // neither).
  EXPECT_GE(seenWithout3d, 28);
  EXPECT_LE(seenWithout3d, 35);
  // The other frames were lifted as usual (measured: every located marker of them).
  EXPECT_GE(positions, (located - locatedWithout3d) * 9 / 10);
  EXPECT_EQ(framesNotStored(rows), 0);  // garbage depth is stored, not dropped
  const auto metrics = daemon.get("/metrics");
  EXPECT_NE(metrics.second.find("\narmcap_frames_garbage_depth_total 30\n"), std::string::npos)
      << metrics.second;
  EXPECT_EQ(daemon.terminate(), 0) << daemon.log();
}

// Expectation (a judgement: a camera whose every frame is unusable for longer than
// stall_timeout_s cannot record, whatever it still sends): 150 wrong-size frames (about 5 s)
// mid-session are a camera fault like a stall: the session is cut short and kept, the box
// shows fault with "camera frames unusable for 2.0 s: ..." (logged once over the reconnects)
// and is idle again once good frames return. Then the same with 150 frames of 0xFFFF depth.
TEST(CameraFaults, BadFramesBeyondTheStallTimeoutAreACameraFault) {
  FaultDaemon daemon("persistent");
  daemon.schedule = windowFarFromNow();
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  const std::pair<const char*, const char*> cases[] = {
      {"badsize 150",
       "camera frames unusable for 2.0 s: size differs from the camera's intrinsics"},
      {"garbage 150 saturated", "camera frames unusable for 2.0 s: depth is noise"}};
  int64_t session = 0;
  for (const auto& [command, reason] : cases) {
    SCOPED_TRACE(command);
    startRecording(daemon, ++session);
    const auto sent = std::chrono::steady_clock::now();
    daemon.camera(command);
    ASSERT_TRUE(waitForState(daemon, "fault", 6)) << daemon.log();
    std::printf("%s: fault after %.2f s\n", command, secondsSince(sent));
    EXPECT_NE(daemon.get("/api/v1/status").second.find(reason), std::string::npos)
        << daemon.get("/api/v1/status").second;
    EXPECT_TRUE(daemon.ledSeen("fault")) << daemon.leds();
    {
      Storage storage(daemon.database());
      const SessionInfo info = *storage.session(session);
      EXPECT_EQ(info.endReason, EndReason::CameraLost);
      EXPECT_TRUE(info.cutShort);
      EXPECT_GT(info.sampleCount, 20);
    }
    // The 150 frames take ~5 s at 30 Hz, longer on a loaded machine.
    ASSERT_TRUE(waitForState(daemon, "idle", 40)) << daemon.log();
    EXPECT_EQ(logCount(daemon, reason), 1) << daemon.log();
  }
  EXPECT_TRUE(daemon.running());
  EXPECT_EQ(daemon.terminate(), 0) << daemon.log();
}
