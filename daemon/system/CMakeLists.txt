# daemon/system: configuration (toml++), logging, sd_notify and the event loop of armcapd.
armcap_library(daemon_system ROOT ${ARMCAP_DAEMON_INCLUDE}
  SOURCES config.cpp log.cpp notify.cpp event_loop.cpp
  PUBLIC Threads::Threads
  PRIVATE tomlplusplus::tomlplusplus)
