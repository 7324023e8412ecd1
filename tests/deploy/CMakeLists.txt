# Deployment checks: the systemd unit (verify + exposure score) and the Debian package.
if(TARGET armcapd)
  add_test(NAME deploy.unit_verify_and_security
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_unit.sh
                   ${PROJECT_SOURCE_DIR}/deploy/systemd/armcapd.service.in $<TARGET_FILE:armcapd>)
  set_tests_properties(deploy.unit_verify_and_security PROPERTIES LABELS system TIMEOUT 60)
endif()
# The man pages render cleanly and name every command and option the programs' --help shows.
if(TARGET armcapd AND TARGET armcap)
  add_test(NAME deploy.man_pages_match_help
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_man_pages.sh
                   ${PROJECT_SOURCE_DIR}/deploy/man $<TARGET_FILE:armcap> $<TARGET_FILE:armcapd>)
  set_tests_properties(deploy.man_pages_match_help PROPERTIES LABELS system TIMEOUT 60)
endif()
# Builds armcap_<version>_<arch>.deb from this build tree and checks contents, metadata and
# lintian (findings explained in lintian-explained.txt).
add_test(NAME deploy.debian_package
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_package.sh ${PROJECT_BINARY_DIR} ${PROJECT_VERSION})
set_tests_properties(deploy.debian_package PROPERTIES LABELS system TIMEOUT 300 RUN_SERIAL TRUE)
