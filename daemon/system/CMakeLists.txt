# daemon/system: logging, sd_notify and the event loop of armcapd; the configuration's types
# (config.h), and the configuration file's key table and reader (daemon_settings, toml++).
armcap_library(daemon_system ROOT ${ARMCAP_DAEMON_INCLUDE}
  SOURCES config.cpp log.cpp notify.cpp event_loop.cpp state_file.cpp
  PUBLIC Threads::Threads)
# The one key table (settings.h) fills the pipeline's settings structs too, for armcapd and
# for `armcap process/ik --config`.
armcap_library(daemon_settings ROOT ${ARMCAP_DAEMON_INCLUDE}
  SOURCES settings.cpp
  PUBLIC daemon_system daemon_pipeline
  PRIVATE tomlplusplus::tomlplusplus)
