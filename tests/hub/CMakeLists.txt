# tests/hub: armcap-hub against a real PostgreSQL 15 server and real armcapd kiosks on loopback.
# The fixture hub_postgres starts one server for all of them (test_postgres.sh, as a non-root
# user, unix socket only); each test makes its own database. It skips (77) only when the
# server's binaries are missing, and the tests then skip with its reason. Every test's name
# starts with "hub" (`ctest -R hub`).
set(ARMCAP_TEST_POSTGRES_DIR ${CMAKE_CURRENT_BINARY_DIR}/postgres)
add_test(NAME hub_postgres_start
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_postgres.sh start ${ARMCAP_TEST_POSTGRES_DIR})
set_tests_properties(hub_postgres_start PROPERTIES FIXTURES_SETUP hub_postgres
                     SKIP_RETURN_CODE 77 LABELS system TIMEOUT 60)
add_test(NAME hub_postgres_stop
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_postgres.sh stop ${ARMCAP_TEST_POSTGRES_DIR})
set_tests_properties(hub_postgres_stop PROPERTIES FIXTURES_CLEANUP hub_postgres
                     LABELS system TIMEOUT 60)
set(ARMCAP_HUB_TEST_PROPERTIES FIXTURES_REQUIRED hub_postgres
    ENVIRONMENT ARMCAP_TEST_POSTGRES=${ARMCAP_TEST_POSTGRES_DIR})

armcap_test(hub_postgres_test
  SOURCES hub_postgres_test.cpp
  LIBS PkgConfig::LIBPQ
  LABELS system
  PREFIX hub.
  PROPERTIES ${ARMCAP_HUB_TEST_PROPERTIES})

# The real armcap-hub and real armcapd kiosks (sim camera and button) on loopback.
armcap_test(hub_system_test
  SOURCES hub_system_test.cpp
  LIBS daemon_storage PkgConfig::LIBPQ PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
  LABELS system
  PREFIX hub.
  TIMEOUT 300
  PROPERTIES ${ARMCAP_HUB_TEST_PROPERTIES})
add_dependencies(hub_system_test armcapd armcap-hub)

# The hub's database layer and configuration, without kiosks.
armcap_test(hub_database_test
  SOURCES hub_database_test.cpp
  LIBS daemon_hub PkgConfig::LIBPQ
  LABELS system
  PREFIX hub.
  PROPERTIES ${ARMCAP_HUB_TEST_PROPERTIES})

# The FHIR R4 export of a stored session (and armcap-hub --fhir), held to R4's rules.
armcap_test(hub_fhir_test
  SOURCES hub_fhir_test.cpp
  LIBS daemon_hub PkgConfig::LIBPQ nlohmann_json::nlohmann_json
  LABELS system
  PREFIX hub.
  PROPERTIES ${ARMCAP_HUB_TEST_PROPERTIES})
add_dependencies(hub_fhir_test armcap-hub)

# The clinic dashboard of the real armcap-hub over HTTPS: logins, patients, progress, sessions.
armcap_test(hub_dashboard_test
  SOURCES hub_dashboard_test.cpp
  LIBS daemon_hub PkgConfig::LIBPQ PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
  LABELS system
  PREFIX hub.
  PROPERTIES ${ARMCAP_HUB_TEST_PROPERTIES})
add_dependencies(hub_dashboard_test armcap-hub)

# The clinic dashboard in headless Chromium (dashboard_browser.py drives it over the DevTools
# protocol) against the real armcap-hub holding three real kiosks' sessions.
armcap_test(hub_dashboard_browser_test
  SOURCES hub_dashboard_browser_test.cpp
  LIBS daemon_storage PkgConfig::LIBPQ PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
  LABELS system
  PREFIX hub.
  PROPERTIES ${ARMCAP_HUB_TEST_PROPERTIES})
target_compile_definitions(hub_dashboard_browser_test PRIVATE
  HUB_DASHBOARD_BROWSER_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/dashboard_browser.py")
add_dependencies(hub_dashboard_browser_test armcapd armcap-hub)
