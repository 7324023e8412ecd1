// The session state machine of session_machine.h: one switch per state, as in its table.
#include <armcap/daemon/session_machine.h>

namespace armcap::daemon {

const char* boxStateName(BoxState state) {
  switch (state) {
    case BoxState::Idle:
      return "idle";
    case BoxState::Recording:
      return "recording";
    case BoxState::Processing:
      return "processing";
    case BoxState::Fault:
      return "fault";
  }
  return "?";
}

const char* sessionEventName(SessionEvent event) {
  switch (event) {
    case SessionEvent::ButtonPress:
      return "button press";
    case SessionEvent::StartRequest:
      return "start request";
    case SessionEvent::StopRequest:
      return "stop request";
    case SessionEvent::MaxDuration:
      return "maximum duration";
    case SessionEvent::CameraLost:
      return "camera lost";
    case SessionEvent::CameraRestored:
      return "camera restored";
    case SessionEvent::JobStarted:
      return "job started";
    case SessionEvent::JobFinished:
      return "job finished";
    case SessionEvent::Shutdown:
      return "shutdown";
  }
  return "?";
}

SessionMachine::SessionMachine(bool cameraAvailable, std::string faultReason)
    : state_(cameraAvailable ? BoxState::Idle : BoxState::Fault),
      cameraAvailable_(cameraAvailable),
      faultReason_(cameraAvailable ? "" : std::move(faultReason)) {}

Transition SessionMachine::stay(const std::string& rejection) const {
  Transition t;
  t.next = state_;
  t.accepted = rejection.empty();
  t.rejection = rejection;
  return t;
}

Transition SessionMachine::to(BoxState next) {
  state_ = next;
  if (next != BoxState::Fault) faultReason_.clear();
  Transition t;
  t.next = next;
  return t;
}

Transition SessionMachine::handle(SessionEvent event, const std::string& detail) {
  // Facts every state remembers, whatever the transition.
  if (event == SessionEvent::JobStarted) jobRunning_ = true;
  if (event == SessionEvent::JobFinished) jobRunning_ = false;
  if (event == SessionEvent::CameraRestored) cameraAvailable_ = true;
  if (event == SessionEvent::CameraLost) cameraAvailable_ = false;
  const std::string lostReason = detail.empty() ? "camera lost" : detail;

  switch (state_) {
    case BoxState::Idle:
      switch (event) {
        case SessionEvent::ButtonPress:
        case SessionEvent::StartRequest: {
          Transition t = to(BoxState::Recording);
          t.startSession = true;
          return t;
        }
        case SessionEvent::StopRequest:
          return stay("not recording");
        case SessionEvent::JobStarted:
          return to(BoxState::Processing);
        case SessionEvent::CameraLost: {
          Transition t = to(BoxState::Fault);
          faultReason_ = lostReason;
          return t;
        }
        default:
          return stay("");
      }

    case BoxState::Recording:
      switch (event) {
        case SessionEvent::ButtonPress:
        case SessionEvent::StopRequest:
        case SessionEvent::MaxDuration:
        case SessionEvent::Shutdown: {
          Transition t = to(BoxState::Idle);
          t.stopSession = true;
          t.endReason = event == SessionEvent::ButtonPress   ? EndReason::Button
                        : event == SessionEvent::StopRequest ? EndReason::Api
                        : event == SessionEvent::MaxDuration ? EndReason::MaxDuration
                                                             : EndReason::Shutdown;
          t.cutShort = event == SessionEvent::Shutdown;
          return t;
        }
        case SessionEvent::StartRequest:
          return stay("already recording");
        case SessionEvent::CameraLost: {
          Transition t = to(BoxState::Fault);
          faultReason_ = lostReason;
          t.stopSession = true;
          t.endReason = EndReason::CameraLost;
          t.cutShort = true;
          return t;
        }
        default:
          return stay("");
      }

    case BoxState::Processing:
      switch (event) {
        case SessionEvent::ButtonPress:
        case SessionEvent::StartRequest: {
          Transition t = to(BoxState::Recording);
          t.startSession = true;
          t.cancelJob = true;
          return t;
        }
        case SessionEvent::StopRequest:
          return stay("not recording");
        case SessionEvent::JobFinished:
          return to(BoxState::Idle);
        case SessionEvent::CameraLost: {
          Transition t = to(BoxState::Fault);
          faultReason_ = lostReason;
          return t;
        }
        default:
          return stay("");
      }

    case BoxState::Fault:
      switch (event) {
        case SessionEvent::ButtonPress:
        case SessionEvent::StartRequest:
          return stay("camera unavailable: " + faultReason_);
        case SessionEvent::StopRequest:
          return stay("not recording");
        case SessionEvent::CameraRestored:
          return to(jobRunning_ ? BoxState::Processing : BoxState::Idle);
        case SessionEvent::CameraLost:
          faultReason_ = lostReason;
          return stay("");
        default:
          return stay("");
      }
  }
  return stay("");
}

}  // namespace armcap::daemon
