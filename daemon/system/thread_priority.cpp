#include <armcap/daemon/thread_priority.h>

#include <sched.h>
#include <sys/resource.h>

namespace armcap::daemon {

void lowerThisThreadsPriority(ThreadPriority priority) {
  if (priority == ThreadPriority::Idle) {
    sched_param none{};
    sched_setscheduler(0, SCHED_IDLE, &none);
  }
  // PRIO_PROCESS with 0 is the calling thread on Linux (its own nice value).
  setpriority(PRIO_PROCESS, 0, priority == ThreadPriority::Idle ? 19 : 10);
}

}  // namespace armcap::daemon
