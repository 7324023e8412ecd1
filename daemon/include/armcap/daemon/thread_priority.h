// Background threads' place beside the capture thread, which must keep the camera's rate.
#pragma once

namespace armcap::daemon {

enum class ThreadPriority {
  /// nice 10: runs at once, but the capture thread wins the CPU about nine times in ten
  /// (camera checks: gravity from the depth planes).
  Low,
  /// SCHED_IDLE and nice 19: runs only on CPU nothing else wants (the nightly IK).
  Idle,
};

/// Lowers the calling thread only (Linux applies both per thread). Failure is harmless:
/// the thread just runs at the priority it had.
void lowerThisThreadsPriority(ThreadPriority priority);

}  // namespace armcap::daemon
