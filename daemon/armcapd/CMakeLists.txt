# daemon/armcapd: the appliance daemon: the session state machine, capture and job threads
# (daemon_core, testable without the binary) and main.cpp (init in order, tear down in reverse).
armcap_library(daemon_core ROOT ${ARMCAP_DAEMON_INCLUDE}
  SOURCES session_machine.cpp capture_loop.cpp session_processing.cpp appliance.cpp
          appliance_startup.cpp appliance_status.cpp appliance_storage_full.cpp appliance_calibration.cpp
          appliance_camera_check.cpp
          disk_reserve.cpp
  PUBLIC daemon_storage daemon_system daemon_settings daemon_jobs daemon_pipeline hal_gpio hal_replay
  PRIVATE daemon_version)

add_executable(armcapd main.cpp api_backend.cpp session_retention.cpp)
target_link_libraries(armcapd PRIVATE daemon_core daemon_api daemon_formats daemon_version CLI11::CLI11
                                      armcap_warnings)
install(TARGETS armcapd RUNTIME DESTINATION sbin)
