# The armcap command-line tool: one cmd_<name>.cpp per subcommand of daemon/armcap/cli.md.
add_executable(armcap
  main.cpp
  cli_common.cpp
  cmd_eval.cpp
)
target_include_directories(armcap PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(armcap PRIVATE daemon_version CLI11::CLI11 armcap_warnings)
target_link_libraries(armcap PRIVATE algo_eval daemon_formats nlohmann_json::nlohmann_json)  # cmd_eval
# cmd_cameras: the installer's check over every camera backend built in.
target_sources(armcap PRIVATE cmd_cameras.cpp)
get_property(ARMCAP_CAMERA_BACKEND_LIBRARIES GLOBAL PROPERTY ARMCAP_CAMERA_BACKEND_LIBRARIES)
get_property(ARMCAP_CAMERA_BACKEND_DEFINITIONS GLOBAL PROPERTY ARMCAP_CAMERA_BACKEND_DEFINITIONS)
target_link_libraries(armcap PRIVATE hal_core hal_recorder ${ARMCAP_CAMERA_BACKEND_LIBRARIES})  # hal_recorder: --record
set_property(SOURCE cmd_cameras.cpp APPEND PROPERTY COMPILE_DEFINITIONS
             ${ARMCAP_CAMERA_BACKEND_DEFINITIONS})
# cmd_ik: the trajectory stage (resample, gap fill, filter, IK) on a TRC file.
target_sources(armcap PRIVATE cmd_ik.cpp)
target_link_libraries(armcap PRIVATE daemon_pipeline daemon_settings)  # daemon_settings: --config
# cmd_markers: the printable A4 marker sheet (the one file using the aruco drawing API).
target_sources(armcap PRIVATE cmd_markers.cpp)
target_link_libraries(armcap PRIVATE opencv_core opencv_imgproc opencv_imgcodecs opencv_aruco)
# cmd_process: recording -> markers -> angles (daemon_pipeline: marker and trajectory stages).
target_sources(armcap PRIVATE cmd_process.cpp)
# cmd_calibrate: the mounting from a capture of the calibration sheet (daemon_pipeline).
target_sources(armcap PRIVATE cmd_calibrate.cpp)
# cmd_simulate: synthetic recordings from the simulated Kinect, with ground truth.
target_sources(armcap PRIVATE cmd_simulate.cpp)
target_link_libraries(armcap PRIVATE daemon_pipeline daemon_formats hal_replay)
install(TARGETS armcap RUNTIME DESTINATION bin)
