# tests/fuzz: one libFuzzer target per parser of outside input, seed corpora, regressions.
#
# Each target (fuzz_<name>.cpp, an LLVMFuzzerTestOneInput) is built two ways:
#   always            fuzz_replay_<name>: replay_main.cpp runs corpus/<name>/ once, as the
#                     unit test fuzz_corpus_<name> (seeds and every input that once crashed)
#   ARMCAP_FUZZ=ON    fuzz_<name>: clang++-14, -fsanitize=fuzzer,address,undefined, built by
#                     the `fuzz` target; tests/fuzz/run_fuzzers.sh runs each for a bounded time
add_custom_target(fuzz)

# armcap_fuzz_target(NAME SOURCES ... LIBS ...)
function(armcap_fuzz_target name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  add_executable(fuzz_replay_${name} replay_main.cpp ${ARG_SOURCES})
  target_link_libraries(fuzz_replay_${name} PRIVATE ${ARG_LIBS} armcap_warnings)
  add_test(NAME fuzz_corpus_${name} COMMAND fuzz_replay_${name} ${corpus})
  set_tests_properties(fuzz_corpus_${name} PROPERTIES LABELS unit TIMEOUT 120)
  if(ARMCAP_FUZZ)
    add_executable(fuzz_${name} ${ARG_SOURCES})
    target_link_libraries(fuzz_${name} PRIVATE ${ARG_LIBS} armcap_warnings)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    add_dependencies(fuzz fuzz_${name})
  endif()
endfunction()

armcap_fuzz_target(trc SOURCES fuzz_trc.cpp LIBS daemon_formats)
armcap_fuzz_target(vicon_csv SOURCES fuzz_vicon_csv.cpp LIBS daemon_formats)
armcap_fuzz_target(angles_csv SOURCES fuzz_angles_csv.cpp LIBS daemon_formats)
armcap_fuzz_target(mot SOURCES fuzz_mot.cpp LIBS daemon_formats)
armcap_fuzz_target(config SOURCES fuzz_config.cpp LIBS daemon_settings)
armcap_fuzz_target(recording SOURCES fuzz_recording.cpp LIBS hal_replay)
armcap_fuzz_target(process_config SOURCES fuzz_process_config.cpp LIBS daemon_settings)
# The REST API over a loopback socket (daemon/api has no in-process request entry point).
if(TARGET daemon_api)
  armcap_fuzz_target(api SOURCES fuzz_api.cpp LIBS daemon_api daemon_storage)
endif()

# Parser bugs the fuzz targets (or writing them) found, each test named after what it caught.
armcap_test(fuzz_regressions_formats_test
  SOURCES regressions/formats_regression_test.cpp
  LIBS daemon_formats
  LABELS unit)
armcap_test(fuzz_regressions_recording_test
  SOURCES regressions/recording_regression_test.cpp
  LIBS hal_replay
  LABELS unit)
armcap_test(fuzz_regressions_config_test
  SOURCES regressions/config_regression_test.cpp
  LIBS daemon_settings
  LABELS unit)
armcap_test(fuzz_regressions_process_config_test
  SOURCES regressions/process_config_regression_test.cpp
  LIBS daemon_settings
  LABELS unit)
if(TARGET daemon_api)
  armcap_test(fuzz_regressions_api_test
    SOURCES regressions/api_regression_test.cpp
    LIBS daemon_api nlohmann_json::nlohmann_json
    LABELS unit)
  target_include_directories(fuzz_regressions_api_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/api)
endif()
