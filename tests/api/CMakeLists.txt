# tests/api: armcapd's REST API and dashboard (issue 7).
armcap_test(api_unit_test
  SOURCES api_unit_test.cpp api_server_test.cpp api_recordings_test.cpp tls_certificate_test.cpp
  LIBS daemon_api PkgConfig::HTTPLIB
  LABELS unit)

# The real armcapd on loopback (sim camera, sim GPIO, port 0): endpoints, auth, TLS, errors.
armcap_test(api_system_test
  SOURCES api_system_test.cpp
  LIBS daemon_storage PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
  LABELS system
  TIMEOUT 600)
add_dependencies(api_system_test armcapd)

# The dashboard in a real headless browser (Debian's chromium); skips when it is missing.
add_test(NAME api_dashboard_browser_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/dashboard_browser_test.sh
                 $<TARGET_FILE:armcapd> ${CMAKE_CURRENT_BINARY_DIR}/artefacts)
set_tests_properties(api_dashboard_browser_test PROPERTIES LABELS system TIMEOUT 300
                     SKIP_RETURN_CODE 77)

# Movement metrics and progress over a real SQLite file and the HTTP server (fake backend),
# and the dashboard's progress view of them in headless chromium (skipped without it).
armcap_test(api_metrics_test
  SOURCES api_metrics_test.cpp
  LIBS daemon_api daemon_core PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
  LABELS system)

# The real armcapd against abusive clients on raw sockets: limits, deadlines, refusals.
armcap_test(api_abuse_test
  SOURCES api_abuse_test.cpp
  LIBS PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
  LABELS system
  TIMEOUT 300)
add_dependencies(api_abuse_test armcapd)
