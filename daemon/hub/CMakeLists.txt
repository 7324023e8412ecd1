# daemon/hub: armcap-hub, the clinic's puller of kiosks into PostgreSQL (daemon/hub/hub.md).
# libpq (hub_database.cpp), cpp-httplib and OpenSSL (kiosk_client.cpp) and nlohmann json
# (hub_puller.cpp, fhir_export.cpp) stay in their .cpp files.
armcap_library(daemon_hub ROOT ${ARMCAP_DAEMON_INCLUDE}
  SOURCES hub_config.cpp hub_schema.cpp hub_database.cpp kiosk_client.cpp hub_puller.cpp
          fhir_export.cpp
  PUBLIC daemon_storage daemon_system
  PRIVATE algo_metrics PkgConfig::LIBPQ PkgConfig::HTTPLIB OpenSSL::SSL OpenSSL::Crypto
          nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus)

add_executable(armcap-hub main.cpp hub_metrics_server.cpp)
target_link_libraries(armcap-hub PRIVATE daemon_hub daemon_system daemon_version CLI11::CLI11
                                         PkgConfig::MICROHTTPD armcap_warnings)
# Not in the kiosk's package (it would pull libpq onto every kiosk): its own component,
# installed only when asked (cmake --install BUILD --component hub).
install(TARGETS armcap-hub RUNTIME DESTINATION sbin COMPONENT hub EXCLUDE_FROM_ALL)
