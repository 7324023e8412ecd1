# daemon/armcapd: the appliance daemon: the session state machine, capture and job threads
# (daemon_core, testable without the binary) and main.cpp (init in order, tear down in reverse).
armcap_library(daemon_core ROOT ${ARMCAP_DAEMON_INCLUDE}
  SOURCES session_machine.cpp
  PUBLIC daemon_storage daemon_system)
