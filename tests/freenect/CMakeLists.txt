# tests/freenect: the libfreenect backend through fakenect, libfreenect's own replay (a
# second libfreenect.so in the package's fakenect/ folder that plays the dump FAKENECT_PATH
# names, loaded through LD_LIBRARY_PATH as Debian's `fakenect` wrapper does). The dumps are
# written by fakenect-dump from a simulated recording and from real Kinect frames (fixture
# fakenect_dumps). `ctest -R fakenect` runs them all; each skips, saying so, when the
# fakenect library is missing.
if(NOT ARMCAP_WITH_FREENECT)
  return()
endif()

set(ARMCAP_FAKENECT_DIR /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/fakenect CACHE PATH
    "folder of fakenect's libfreenect.so.0.5 (Debian: libfreenect0.5)")
set(dumps ${CMAKE_CURRENT_BINARY_DIR}/dumps)

add_executable(fakenect_dump fakenect_dump_main.cpp fakenect_dump.cpp)
target_include_directories(fakenect_dump PRIVATE ${PROJECT_SOURCE_DIR}/hal/freenect)
target_link_libraries(fakenect_dump PRIVATE hal_freenect hal_replay opencv_core opencv_imgcodecs
                      PkgConfig::FREENECT armcap_warnings)

set(fakenect_env "LD_LIBRARY_PATH=${ARMCAP_FAKENECT_DIR}" "ARMCAP_FAKENECT_DUMPS=${dumps}")

add_test(NAME fakenect_dumps
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/make_dumps.sh $<TARGET_FILE:armcap>
                 $<TARGET_FILE:fakenect_dump> ${dumps} ${ARMCAP_FAKENECT_DIR} ${ARMCAP_TEST_DATA_DIR})
set_tests_properties(fakenect_dumps PROPERTIES LABELS system TIMEOUT 120 SKIP_RETURN_CODE 77
                     FIXTURES_SETUP fakenect_dumps)

# fakenect plays one dump once per process: every case is its own process (a gtest filter).
add_executable(fakenect_camera_test fakenect_camera_test.cpp)
target_include_directories(fakenect_camera_test PRIVATE ${PROJECT_SOURCE_DIR}/hal/freenect)
target_link_libraries(fakenect_camera_test PRIVATE hal_freenect hal_replay opencv_core
                      opencv_imgcodecs GTest::gtest GTest::gtest_main armcap_warnings)
target_compile_definitions(fakenect_camera_test PRIVATE ARMCAP_TEST_DATA_DIR="${ARMCAP_TEST_DATA_DIR}"
                           ARMCAP_FAKENECT_DIR="${ARMCAP_FAKENECT_DIR}")
foreach(case SimulatedDumpGivesTheRecordingBackAsAKinectWould RealKinectFrameKeepsItsDepth)
  add_test(NAME fakenect_camera_${case}
           COMMAND fakenect_camera_test --gtest_filter=FakenectCamera.${case})
  set_tests_properties(fakenect_camera_${case} PROPERTIES LABELS system TIMEOUT 60
                       ENVIRONMENT "${fakenect_env}" FIXTURES_REQUIRED fakenect_dumps
                       SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
endforeach()

# The hardware test of a real Kinect, run under fakenect so that it is known to work.
add_test(NAME fakenect_hardware_test COMMAND freenect_hardware_test)
set_tests_properties(fakenect_hardware_test PROPERTIES LABELS system TIMEOUT 60
                     ENVIRONMENT "${fakenect_env};FAKENECT_PATH=${dumps}/sim"
                     FIXTURES_REQUIRED fakenect_dumps SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")

# armcap cameras and armcap process on a recording made through the freenect backend.
add_test(NAME fakenect_cli_test
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/fakenect_cli_test.sh $<TARGET_FILE:armcap>
                 ${dumps} ${ARMCAP_FAKENECT_DIR})
set_tests_properties(fakenect_cli_test PROPERTIES LABELS system TIMEOUT 120 SKIP_RETURN_CODE 77
                     FIXTURES_REQUIRED fakenect_dumps)

# armcapd with backend = "freenect": a session from the simulated button, the end of the
# dump as a lost camera.
add_executable(fakenect_armcapd_test fakenect_armcapd_test.cpp)
target_link_libraries(fakenect_armcapd_test PRIVATE daemon_storage daemon_pipeline hal_replay
                      GTest::gtest GTest::gtest_main armcap_warnings)
target_compile_definitions(fakenect_armcapd_test PRIVATE ARMCAP_BINARY_DIR="${PROJECT_BINARY_DIR}"
                           ARMCAP_FAKENECT_DIR="${ARMCAP_FAKENECT_DIR}")
foreach(case ButtonSessionIsKeptAndProcessedWhenTheDumpEnds AccelerometerThatTurnsIsACameraMoved)
  add_test(NAME fakenect_armcapd_${case}
           COMMAND fakenect_armcapd_test --gtest_filter=FakenectArmcapd.${case})
  set_tests_properties(fakenect_armcapd_${case} PROPERTIES LABELS system TIMEOUT 120
                       ENVIRONMENT "ARMCAP_FAKENECT_DUMPS=${dumps}" FIXTURES_REQUIRED fakenect_dumps
                       SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
endforeach()
add_dependencies(fakenect_armcapd_test armcapd)
