# tests/daemon: armcapd's configuration, notify, event loop, storage, sessions, jobs, system.
armcap_test(daemon_system_test
  SOURCES config_test.cpp notify_test.cpp event_loop_test.cpp
  LIBS daemon_system daemon_settings
  LABELS unit)
armcap_test(daemon_storage_test
  SOURCES storage_test.cpp
  LIBS daemon_storage PkgConfig::SQLITE3
  LABELS system)
armcap_test(daemon_core_test
  SOURCES session_machine_test.cpp
  LIBS daemon_core
  LABELS unit)
armcap_test(daemon_jobs_test
  SOURCES job_runner_test.cpp
  LIBS daemon_jobs
  LABELS system)
# The real armcapd binary on the sim camera and sim GPIO (ARMCAP_BINARY_DIR/daemon/armcapd).
armcap_test(daemon_armcapd_system_test
  SOURCES armcapd_system_test.cpp
  LIBS daemon_storage algo_calibration PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
  LABELS system
  TIMEOUT 600)
add_dependencies(daemon_armcapd_system_test armcapd)
# The capture thread with a scripted fake camera, writing to SQLite on disk.
armcap_test(daemon_capture_test
  SOURCES capture_loop_test.cpp
  LIBS daemon_core
  LABELS system)
# armcapd's start-up: --check-config against the daemon's own start on the same file, and
# the status snapshot of an in-process Appliance on the sim camera.
armcap_test(daemon_startup_test
  SOURCES armcapd_startup_test.cpp
  LIBS daemon_core
  LABELS system
  TIMEOUT 600)
add_dependencies(daemon_startup_test armcapd)
# cameraSettingsFrom() is declared in the daemon's private appliance_impl.h.
target_include_directories(daemon_startup_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/armcapd)
