# Deployment checks: the systemd unit (verify + exposure score) and the Debian package.
if(TARGET armcapd)
  add_test(NAME deploy.unit_verify_and_security
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_unit.sh
                   ${PROJECT_SOURCE_DIR}/deploy/systemd/armcapd.service.in $<TARGET_FILE:armcapd>)
  set_tests_properties(deploy.unit_verify_and_security PROPERTIES LABELS system TIMEOUT 60)
endif()
