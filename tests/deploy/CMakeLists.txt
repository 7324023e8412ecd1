# Deployment checks: the systemd units (verify + exposure score) and the Debian packages.
if(TARGET armcapd)
  add_test(NAME deploy.unit_verify_and_security
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_unit.sh
                   ${PROJECT_SOURCE_DIR}/deploy/systemd/armcapd.service.in $<TARGET_FILE:armcapd>)
  set_tests_properties(deploy.unit_verify_and_security PROPERTIES LABELS system TIMEOUT 60)
endif()
if(TARGET armcap-hub)
  add_test(NAME deploy.hub_unit_verify_and_security
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_unit.sh
                   ${PROJECT_SOURCE_DIR}/deploy/systemd/armcap-hub.service.in $<TARGET_FILE:armcap-hub>)
  set_tests_properties(deploy.hub_unit_verify_and_security PROPERTIES LABELS system TIMEOUT 60)
  # The configuration the armcap-hub package installs is valid as shipped.
  add_test(NAME deploy.hub_config_is_valid
           COMMAND $<TARGET_FILE:armcap-hub> --config ${PROJECT_SOURCE_DIR}/config/armcap-hub.toml
                   --check-config)
  set_tests_properties(deploy.hub_config_is_valid PROPERTIES LABELS unit TIMEOUT 30)
endif()
# The clinic's network: the WireGuard tool pairs a hub and kiosks (wg-quick accepts every file);
# the Prometheus configuration and alert rules pass promtool and their unit tests, and a real
# Prometheus scrapes a real armcapd over HTTPS with the shipped kiosk scrape config.
add_test(NAME deploy.wireguard_tunnel_configs
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_wireguard.sh
                 ${PROJECT_SOURCE_DIR}/deploy/wireguard/armcap-wg)
set_tests_properties(deploy.wireguard_tunnel_configs PROPERTIES LABELS system TIMEOUT 60)
if(TARGET armcapd)
  add_test(NAME deploy.prometheus_scrapes_and_alerts
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_monitoring.sh
                   ${PROJECT_SOURCE_DIR}/deploy/prometheus
                   ${CMAKE_CURRENT_SOURCE_DIR}/armcap-alerts.test.yml $<TARGET_FILE:armcapd>)
  set_tests_properties(deploy.prometheus_scrapes_and_alerts PROPERTIES LABELS system TIMEOUT 120)
endif()
# The man pages render cleanly and name every command and option the programs' --help shows.
if(TARGET armcapd AND TARGET armcap)
  add_test(NAME deploy.man_pages_match_help
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_man_pages.sh
                   ${PROJECT_SOURCE_DIR}/deploy/man $<TARGET_FILE:armcap> $<TARGET_FILE:armcapd>
                   $<$<TARGET_EXISTS:armcap-hub>:$<TARGET_FILE:armcap-hub>>)
  set_tests_properties(deploy.man_pages_match_help PROPERTIES LABELS system TIMEOUT 60)
endif()
# Builds armcap_<version>_<arch>.deb and armcap-hub_<version>_<arch>.deb from this build tree
# and checks contents, metadata and lintian (findings explained in lintian-explained.txt).
add_test(NAME deploy.debian_package
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_package.sh ${PROJECT_BINARY_DIR} ${PROJECT_VERSION}
                 $<IF:$<TARGET_EXISTS:armcap-hub>,hub,nohub>)
set_tests_properties(deploy.debian_package PROPERTIES LABELS system TIMEOUT 300 RUN_SERIAL TRUE)
