# The armcap command-line tool: one cmd_<name>.cpp per subcommand of spec/cli.md.
add_executable(armcap
  main.cpp
  cli_common.cpp
  cmd_eval.cpp
)
target_include_directories(armcap PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(armcap PRIVATE daemon_version CLI11::CLI11 armcap_warnings)
target_link_libraries(armcap PRIVATE algo_eval daemon_formats nlohmann_json::nlohmann_json)  # cmd_eval
install(TARGETS armcap RUNTIME DESTINATION bin)
