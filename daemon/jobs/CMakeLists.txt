# daemon/jobs: the nightly queue: schedule window and the low-priority job thread.
armcap_library(daemon_jobs ROOT ${ARMCAP_DAEMON_INCLUDE}
  SOURCES job_runner.cpp
  PUBLIC daemon_storage daemon_system Threads::Threads)
