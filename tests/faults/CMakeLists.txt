# tests/faults: injected faults against the real armcapd (issue 9): storage, camera, jobs, clock.
armcap_test(faults_storage_test
  SOURCES storage_faults_test.cpp
  LIBS daemon_storage PkgConfig::SQLITE3 PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
  LABELS system
  TIMEOUT 120)
add_dependencies(faults_storage_test armcapd)
armcap_test(faults_camera_test
  SOURCES camera_faults_test.cpp
  LIBS daemon_storage PkgConfig::HTTPLIB
  LABELS system
  TIMEOUT 120)
add_dependencies(faults_camera_test armcapd)
armcap_test(faults_job_test
  SOURCES job_faults_test.cpp
  LIBS daemon_jobs daemon_system PkgConfig::HTTPLIB
  LABELS system
  TIMEOUT 120)
add_dependencies(faults_job_test armcapd)
