# daemon/hub: armcap-hub, the clinic's puller of kiosks into PostgreSQL (daemon/hub/hub.md).
# libpq (hub_database.cpp), cpp-httplib and OpenSSL (kiosk_client.cpp) and nlohmann json
# (hub_puller.cpp, fhir_export.cpp) stay in their .cpp files.
armcap_library(daemon_hub ROOT ${ARMCAP_DAEMON_INCLUDE}
  SOURCES hub_config.cpp hub_schema.cpp hub_database.cpp kiosk_client.cpp hub_puller.cpp
          fhir_export.cpp
  PUBLIC daemon_storage daemon_system
  PRIVATE algo_metrics PkgConfig::LIBPQ PkgConfig::HTTPLIB OpenSSL::SSL OpenSSL::Crypto
          nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus)

# The clinic dashboard's files, with the kiosk dashboard's plots and style sheet, embedded like the
# kiosk's (daemon/api/embed_assets.cmake): the hub serves them with no file to install.
set(HUB_DASHBOARD_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/index.html
                          ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/app.js
                          ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/hub.css
                          ${PROJECT_SOURCE_DIR}/daemon/api/dashboard/plot.js
                          ${PROJECT_SOURCE_DIR}/daemon/api/dashboard/style.css)
set(HUB_DASHBOARD_DIR ${CMAKE_CURRENT_BINARY_DIR}/dashboard)
set(HUB_DASHBOARD_CPP ${CMAKE_CURRENT_BINARY_DIR}/generated/hub_dashboard_assets.cpp)
add_custom_command(
  OUTPUT ${HUB_DASHBOARD_CPP}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${HUB_DASHBOARD_DIR}
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${HUB_DASHBOARD_SOURCES} ${HUB_DASHBOARD_DIR}
  COMMAND ${CMAKE_COMMAND} -DASSET_DIR=${HUB_DASHBOARD_DIR} -DOUTPUT=${HUB_DASHBOARD_CPP}
          "-DASSETS=index.html|text/html,plot.js|text/javascript,app.js|text/javascript,style.css|text/css,hub.css|text/css"
          -DARRAY=kHubDashboardAssets
          -DHEADER=hub_dashboard_assets.h -P ${PROJECT_SOURCE_DIR}/daemon/api/embed_assets.cmake
  DEPENDS ${HUB_DASHBOARD_SOURCES} ${PROJECT_SOURCE_DIR}/daemon/api/embed_assets.cmake
  COMMENT "Embedding the clinic dashboard (index.html, plot.js, app.js, style.css, hub.css)"
  VERBATIM)

# libmicrohttpd (with GnuTLS: the dashboard's HTTPS), libcrypt (yescrypt password hashes) and
# nlohmann json stay in the executable's .cpp files.
add_executable(armcap-hub main.cpp hub_http.cpp hub_metrics_server.cpp hub_dashboard_server.cpp
                          hub_passwords.cpp ${HUB_DASHBOARD_CPP})
target_include_directories(armcap-hub PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                              ${PROJECT_SOURCE_DIR}/daemon/api)
target_link_libraries(armcap-hub PRIVATE daemon_hub daemon_system daemon_version CLI11::CLI11
                                         PkgConfig::MICROHTTPD nlohmann_json::nlohmann_json crypt
                                         armcap_warnings)
# Not in the kiosk's package (it would pull libpq onto every kiosk): its own component,
# installed only when asked (cmake --install BUILD --component hub).
install(TARGETS armcap-hub RUNTIME DESTINATION sbin COMPONENT hub EXCLUDE_FROM_ALL)
