# daemon/api: armcapd's REST API, bearer auth, TLS, /metrics and the embedded dashboard.
# The server is libmicrohttpd (Debian's, with GnuTLS for HTTPS); README "The REST API" says why.
set(ARMCAP_DASHBOARD_FILES ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/index.html
                           ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/plot.js
                           ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/app.js
                           ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/style.css)
set(ARMCAP_DASHBOARD_CPP ${CMAKE_CURRENT_BINARY_DIR}/generated/dashboard_assets.cpp)
add_custom_command(
  OUTPUT ${ARMCAP_DASHBOARD_CPP}
  COMMAND ${CMAKE_COMMAND} -DASSET_DIR=${CMAKE_CURRENT_SOURCE_DIR}/dashboard
          -DOUTPUT=${ARMCAP_DASHBOARD_CPP} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  DEPENDS ${ARMCAP_DASHBOARD_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  COMMENT "Embedding the dashboard (index.html, plot.js, app.js, style.css)")

armcap_library(daemon_api ROOT ${ARMCAP_DAEMON_INCLUDE}
  SOURCES api_server.cpp api_views.cpp api_token.cpp api_recordings.cpp tls_certificate.cpp
          ${ARMCAP_DASHBOARD_CPP}
  PUBLIC daemon_storage daemon_system
  PRIVATE daemon_formats algo_metrics PkgConfig::MICROHTTPD PkgConfig::GNUTLS nlohmann_json::nlohmann_json)
target_include_directories(daemon_api PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
