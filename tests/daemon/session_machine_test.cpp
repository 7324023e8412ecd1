// The session state machine, row by row of the table in session_machine.h.
#include <armcap/daemon/session_machine.h>

#include <gtest/gtest.h>

using namespace armcap::daemon;
using E = SessionEvent;
using S = BoxState;

namespace {

// A machine driven into `state` through legal events.
SessionMachine machineIn(S state, bool jobRunning = false) {
  SessionMachine m(true);
  if (jobRunning || state == S::Processing) m.handle(E::JobStarted);
  if (state == S::Recording) {
    if (jobRunning) m.handle(E::JobFinished);
    m.handle(E::ButtonPress);
  }
  if (state == S::Fault) m.handle(E::CameraLost, "camera unplugged");
  EXPECT_EQ(m.state(), state);
  return m;
}

void expectStart(const Transition& t, bool cancelJob) {
  EXPECT_TRUE(t.accepted);
  EXPECT_EQ(t.next, S::Recording);
  EXPECT_TRUE(t.startSession);
  EXPECT_FALSE(t.stopSession);
  EXPECT_EQ(t.cancelJob, cancelJob);
}

void expectStop(const Transition& t, S next, EndReason reason, bool cutShort) {
  EXPECT_TRUE(t.accepted);
  EXPECT_EQ(t.next, next);
  EXPECT_TRUE(t.stopSession);
  EXPECT_FALSE(t.startSession);
  EXPECT_EQ(t.endReason, reason);
  EXPECT_EQ(t.cutShort, cutShort);
}

void expectRejected(SessionMachine& m, E event, const std::string& why) {
  const S before = m.state();
  const Transition t = m.handle(event);
  EXPECT_FALSE(t.accepted);
  EXPECT_EQ(t.rejection, why);
  EXPECT_EQ(t.next, before);
  EXPECT_EQ(m.state(), before);
  EXPECT_FALSE(t.startSession || t.stopSession || t.cancelJob);
}

}  // namespace

TEST(SessionMachine, StartsIdleOrInFault) {
  EXPECT_EQ(SessionMachine(true).state(), S::Idle);
  SessionMachine missing(false, "camera missing: no device");
  EXPECT_EQ(missing.state(), S::Fault);
  EXPECT_EQ(missing.faultReason(), "camera missing: no device");
}

TEST(SessionMachine, IdleRows) {
  {
    auto m = machineIn(S::Idle);
    expectStart(m.handle(E::ButtonPress), false);
  }
  {
    auto m = machineIn(S::Idle);
    expectStart(m.handle(E::StartRequest), false);
  }
  {
    auto m = machineIn(S::Idle);
    expectRejected(m, E::StopRequest, "not recording");
  }
  {
    auto m = machineIn(S::Idle);
    EXPECT_EQ(m.handle(E::JobStarted).next, S::Processing);
  }
  {
    auto m = machineIn(S::Idle);
    const Transition t = m.handle(E::CameraLost, "camera unplugged");
    EXPECT_EQ(t.next, S::Fault);
    EXPECT_FALSE(t.stopSession);
    EXPECT_EQ(m.faultReason(), "camera unplugged");
  }
  {
    auto m = machineIn(S::Idle);
    EXPECT_EQ(m.handle(E::MaxDuration).next, S::Idle);
  }
  {
    auto m = machineIn(S::Idle);
    EXPECT_EQ(m.handle(E::Shutdown).next, S::Idle);
  }
}

TEST(SessionMachine, RecordingRows) {
  {
    auto m = machineIn(S::Recording);
    expectStop(m.handle(E::ButtonPress), S::Idle, EndReason::Button, false);
  }
  {
    auto m = machineIn(S::Recording);
    expectStop(m.handle(E::StopRequest), S::Idle, EndReason::Api, false);
  }
  {
    auto m = machineIn(S::Recording);
    expectStop(m.handle(E::MaxDuration), S::Idle, EndReason::MaxDuration, false);
  }
  {
    auto m = machineIn(S::Recording);
    expectStop(m.handle(E::Shutdown), S::Idle, EndReason::Shutdown, true);
  }
  {
    auto m = machineIn(S::Recording);
    expectRejected(m, E::StartRequest, "already recording");
  }
  {
    auto m = machineIn(S::Recording);
    expectStop(m.handle(E::CameraLost, "camera unplugged"), S::Fault, EndReason::CameraLost, true);
    EXPECT_EQ(m.faultReason(), "camera unplugged");
    EXPECT_FALSE(m.cameraAvailable());
  }
}

TEST(SessionMachine, ProcessingRows) {
  {  // a press while busy processing: the patient does not wait for the job
    auto m = machineIn(S::Processing);
    expectStart(m.handle(E::ButtonPress), true);
  }
  {
    auto m = machineIn(S::Processing);
    expectStart(m.handle(E::StartRequest), true);
  }
  {
    auto m = machineIn(S::Processing);
    expectRejected(m, E::StopRequest, "not recording");
  }
  {
    auto m = machineIn(S::Processing);
    EXPECT_EQ(m.handle(E::JobFinished).next, S::Idle);
  }
  {
    auto m = machineIn(S::Processing);
    const Transition t = m.handle(E::CameraLost, "camera unplugged");
    EXPECT_EQ(t.next, S::Fault);
    EXPECT_FALSE(t.cancelJob);  // the job goes on
    EXPECT_TRUE(m.jobRunning());
  }
}

TEST(SessionMachine, FaultRows) {
  {  // a press while in fault: refused with the reason, nothing starts
    auto m = machineIn(S::Fault);
    expectRejected(m, E::ButtonPress, "camera unavailable: camera unplugged");
  }
  {
    auto m = machineIn(S::Fault);
    expectRejected(m, E::StartRequest, "camera unavailable: camera unplugged");
  }
  {
    auto m = machineIn(S::Fault);
    expectRejected(m, E::StopRequest, "not recording");
  }
  {
    auto m = machineIn(S::Fault);
    EXPECT_EQ(m.handle(E::CameraRestored).next, S::Idle);
    EXPECT_EQ(m.faultReason(), "");
  }
  {  // a job started during the fault shows once the camera is back
    auto m = machineIn(S::Fault);
    EXPECT_EQ(m.handle(E::JobStarted).next, S::Fault);
    EXPECT_EQ(m.handle(E::CameraRestored).next, S::Processing);
  }
  {
    auto m = machineIn(S::Fault, true);
    EXPECT_EQ(m.handle(E::JobFinished).next, S::Fault);
    EXPECT_EQ(m.handle(E::CameraRestored).next, S::Idle);
  }
  {  // the newest reason is the one shown
    auto m = machineIn(S::Fault);
    m.handle(E::CameraLost, "camera stalled for 2 s");
    EXPECT_EQ(m.faultReason(), "camera stalled for 2 s");
  }
}

TEST(SessionMachine, LateEventsAreIgnored) {
  // A MaxDuration timer that fires after the session was stopped by hand changes nothing.
  auto m = machineIn(S::Recording);
  m.handle(E::ButtonPress);
  const Transition t = m.handle(E::MaxDuration);
  EXPECT_TRUE(t.accepted);
  EXPECT_EQ(t.next, S::Idle);
  EXPECT_FALSE(t.stopSession);
  // CameraRestored while Idle is a no-op.
  EXPECT_EQ(m.handle(E::CameraRestored).next, S::Idle);
}

TEST(SessionMachine, FullDayScenario) {
  SessionMachine m(false, "camera missing");
  EXPECT_EQ(m.handle(E::CameraRestored).next, S::Idle);
  EXPECT_TRUE(m.handle(E::ButtonPress).startSession);
  EXPECT_TRUE(m.handle(E::ButtonPress).stopSession);
  EXPECT_EQ(m.handle(E::JobStarted).next, S::Processing);
  EXPECT_TRUE(m.handle(E::ButtonPress).cancelJob);
  EXPECT_EQ(m.handle(E::JobFinished).next, S::Recording);  // the cancelled job ends
  EXPECT_EQ(m.handle(E::CameraLost).endReason, EndReason::CameraLost);
  EXPECT_EQ(m.faultReason(), "camera lost");
  EXPECT_EQ(m.handle(E::CameraRestored).next, S::Idle);
}
