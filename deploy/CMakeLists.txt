# deploy: what an installer puts on a kiosk box and on the clinic's server, and the two Debian
# packages that carry them (install components: "kiosk", the default, and "hub").
#   systemd/  armcapd.service, armcap-hub.service, sysusers.d entries
#   udev/     camera and gpiochip rules             bootstrap.sh, demo.sh  developer set-up
#   debian/   the kiosk's maintainer scripts, debian/hub/ the hub's
#   man/      armcap(1), armcapd(8), armcap-hub(8)
#   wireguard/armcap-wg  the clinic's tunnel    prometheus/  scrape config and alert rules
include(GNUInstallDirs)

set(ARMCAP_UNIT_DIR "/lib/systemd/system" CACHE PATH "Where armcapd.service is installed")
set(ARMCAP_UDEV_DIR "/lib/udev/rules.d" CACHE PATH "Where the udev rules are installed")
set(ARMCAP_SYSUSERS_DIR "/usr/lib/sysusers.d" CACHE PATH "Where the sysusers.d entry is installed")

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/systemd/armcapd.service.in)
  # The unit names the installed daemon's absolute path (systemd requires it).
  set(ARMCAPD_PATH ${CMAKE_INSTALL_FULL_SBINDIR}/armcapd)
  configure_file(systemd/armcapd.service.in ${CMAKE_CURRENT_BINARY_DIR}/armcapd.service @ONLY)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/armcapd.service DESTINATION ${ARMCAP_UNIT_DIR})
endif()
install(FILES udev/60-armcap-camera.rules udev/61-armcap-gpio.rules DESTINATION ${ARMCAP_UDEV_DIR})
install(FILES systemd/armcap.sysusers DESTINATION ${ARMCAP_SYSUSERS_DIR} RENAME armcap.conf)
if(EXISTS ${PROJECT_SOURCE_DIR}/config/armcapd.toml)
  # A conffile (debian/conffiles): dpkg never overwrites the installer's edits on upgrade.
  install(FILES ${PROJECT_SOURCE_DIR}/config/armcapd.toml DESTINATION /etc/armcap)
endif()
install(FILES ${PROJECT_SOURCE_DIR}/README.md debian/copyright DESTINATION ${CMAKE_INSTALL_DOCDIR})

# The hub's files, in the "hub" component only (cmake --install BUILD --component hub, or
# the armcap-hub package): a kiosk never carries them, nor libpq.
set(ARMCAP_HUB_DOCDIR ${CMAKE_INSTALL_DATAROOTDIR}/doc/armcap-hub)
if(ARMCAP_WITH_HUB)
  set(ARMCAP_HUB_PATH ${CMAKE_INSTALL_FULL_SBINDIR}/armcap-hub)
  configure_file(systemd/armcap-hub.service.in ${CMAKE_CURRENT_BINARY_DIR}/armcap-hub.service @ONLY)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/armcap-hub.service DESTINATION ${ARMCAP_UNIT_DIR}
          COMPONENT hub EXCLUDE_FROM_ALL)
  install(FILES systemd/armcap-hub.sysusers DESTINATION ${ARMCAP_SYSUSERS_DIR}
          RENAME armcap-hub.conf COMPONENT hub EXCLUDE_FROM_ALL)
  install(FILES ${PROJECT_SOURCE_DIR}/config/armcap-hub.toml DESTINATION /etc/armcap
          COMPONENT hub EXCLUDE_FROM_ALL)
  install(FILES ${PROJECT_SOURCE_DIR}/daemon/hub/hub.md debian/copyright
          DESTINATION ${ARMCAP_HUB_DOCDIR} COMPONENT hub EXCLUDE_FROM_ALL)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/changelog.gz DESTINATION ${ARMCAP_HUB_DOCDIR}
          COMPONENT hub EXCLUDE_FROM_ALL)
  # The clinic's network: the WireGuard tool and the Prometheus configuration and alerts.
  install(PROGRAMS wireguard/armcap-wg DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/armcap-hub
          COMPONENT hub EXCLUDE_FROM_ALL)
  install(FILES prometheus/prometheus.yml prometheus/armcap-alerts.yml
          DESTINATION ${ARMCAP_HUB_DOCDIR}/examples COMPONENT hub EXCLUDE_FROM_ALL)
endif()
# Debian policy: a native package ships its changelog gzipped, reproducibly (-n: no timestamp).
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/changelog.gz
  COMMAND gzip -n -9 -c ${CMAKE_CURRENT_SOURCE_DIR}/debian/changelog > ${CMAKE_CURRENT_BINARY_DIR}/changelog.gz
  DEPENDS debian/changelog)
add_custom_target(deploy_changelog ALL DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/changelog.gz)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/changelog.gz DESTINATION ${CMAKE_INSTALL_DOCDIR})
# Man pages, gzipped the same way (tests/deploy/check_man_pages.sh keeps them in step with --help).
foreach(page armcap.1 armcapd.8 armcap-hub.8)
  string(REGEX REPLACE ".*\\." "" section ${page})
  add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/${page}.gz
    COMMAND gzip -n -9 -c ${CMAKE_CURRENT_SOURCE_DIR}/man/${page} > ${CMAKE_CURRENT_BINARY_DIR}/${page}.gz
    DEPENDS man/${page})
  list(APPEND ARMCAP_MAN_PAGES ${CMAKE_CURRENT_BINARY_DIR}/${page}.gz)
  if(page STREQUAL "armcap-hub.8" AND ARMCAP_WITH_HUB)
    install(FILES ${CMAKE_CURRENT_BINARY_DIR}/${page}.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man${section}
            COMPONENT hub EXCLUDE_FROM_ALL)
  elseif(NOT page STREQUAL "armcap-hub.8")
    install(FILES ${CMAKE_CURRENT_BINARY_DIR}/${page}.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man${section})
  endif()
endforeach()
add_custom_target(deploy_man_pages ALL DEPENDS ${ARMCAP_MAN_PAGES})

# Debian packages: cpack -G DEB in the build folder gives armcap_<version>_<arch>.deb (the
# kiosk: component "kiosk") and armcap-hub_<version>_<arch>.deb (component "hub").
set(CPACK_PACKAGE_NAME armcap)
set(CPACK_PACKAGE_VENDOR "armcap")
set(CPACK_PACKAGE_CONTACT "armcap maintainers <maintainers@armcap.invalid>")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
set(CPACK_GENERATOR DEB)
set(CPACK_DEB_COMPONENT_INSTALL ON)
if(ARMCAP_WITH_HUB)
  set(CPACK_COMPONENTS_ALL kiosk hub)
else()
  set(CPACK_COMPONENTS_ALL kiosk)
endif()
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "https://armcap.invalid/")
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)  # Depends: derived from the linked shared libraries
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
# Each Description is one string (string(CONCAT)): set() with several strings makes a CMake
# list, whose ';' separators would start every extended line of the control file. Its first
# line is the package's synopsis (`apt show`'s summary). CPackDeb would prepend one summary
# to both packages' text unless the summary is CPack's own default ("NAME built using
# CMake"), so it is set to that.
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_NAME} built using CMake")
set(CPACK_DEBIAN_KIOSK_PACKAGE_NAME armcap)
string(CONCAT CPACK_DEBIAN_KIOSK_DESCRIPTION
    "${PROJECT_DESCRIPTION}\n"
    "armcap tracks three printed markers on a patient's arm with one RGB-D\n"
    "camera and computes shoulder and elbow joint angles with a constrained\n"
    "inverse kinematics (Bonnet et al.). It runs as the armcapd daemon with a\n"
    "start/stop button, status LEDs and a local REST API.")
set(CPACK_DEBIAN_KIOSK_PACKAGE_DEPENDS "systemd, udev")
set(CPACK_DEBIAN_KIOSK_PACKAGE_CONTROL_EXTRA
    ${CMAKE_CURRENT_SOURCE_DIR}/debian/conffiles
    ${CMAKE_CURRENT_SOURCE_DIR}/debian/postinst
    ${CMAKE_CURRENT_SOURCE_DIR}/debian/prerm
    ${CMAKE_CURRENT_SOURCE_DIR}/debian/postrm)
set(CPACK_DEBIAN_HUB_PACKAGE_NAME armcap-hub)
string(CONCAT CPACK_DEBIAN_HUB_DESCRIPTION
    "Clinic hub for armcap arm motion-capture kiosks\n"
    "armcap-hub runs on the clinic's server and pulls the sessions, angles and\n"
    "outcome measures of every armcap kiosk it is configured with into one\n"
    "PostgreSQL database, resuming from a cursor per kiosk, with Prometheus\n"
    "metrics of each kiosk's pulls.")
set(CPACK_DEBIAN_HUB_PACKAGE_DEPENDS "systemd")
set(CPACK_DEBIAN_HUB_PACKAGE_SUGGESTS "postgresql-15")
set(CPACK_DEBIAN_HUB_PACKAGE_CONTROL_EXTRA
    ${CMAKE_CURRENT_SOURCE_DIR}/debian/hub/conffiles
    ${CMAKE_CURRENT_SOURCE_DIR}/debian/hub/postinst
    ${CMAKE_CURRENT_SOURCE_DIR}/debian/hub/prerm
    ${CMAKE_CURRENT_SOURCE_DIR}/debian/hub/postrm)
include(CPack)
