# daemon/pipeline: camera factory and the simulator's scene; recording -> tracker -> signal
# chain -> IK (the ik and vision engineers append their files to this target).
# Every camera backend built in (armcap_camera_backend() in its hal/ folder).
get_property(ARMCAP_CAMERA_BACKEND_LIBRARIES GLOBAL PROPERTY ARMCAP_CAMERA_BACKEND_LIBRARIES)
get_property(ARMCAP_CAMERA_BACKEND_DEFINITIONS GLOBAL PROPERTY ARMCAP_CAMERA_BACKEND_DEFINITIONS)
armcap_library(daemon_pipeline ROOT ${ARMCAP_DAEMON_INCLUDE}
  SOURCES
    camera_factory.cpp
    mounting.cpp             # calibration sheet -> mounting file; a run's body_from_camera
    camera_check.cpp         # "camera moved": the still scene's reference file, depth grids
    sim_protocol_scene.cpp
    trajectory_pipeline.cpp  # ik: marker trajectories -> angles (resample, gaps, filter, IK)
    trajectory_report.cpp    # ik: report.json
    movement_metrics.cpp     # metrics.json: movements and their outcome measures
  PUBLIC hal_core ${ARMCAP_CAMERA_BACKEND_LIBRARIES} algo_motion algo_model daemon_system
  PRIVATE opencv_core opencv_aruco)
target_compile_definitions(daemon_pipeline PRIVATE ${ARMCAP_CAMERA_BACKEND_DEFINITIONS})
# ik: the trajectory stage joins the signal chain, the IK and the file formats.
target_link_libraries(daemon_pipeline PUBLIC algo_ik algo_signal algo_metrics daemon_formats
                      PRIVATE daemon_version nlohmann_json::nlohmann_json)
# vision: camera frames -> tracker -> body-frame markers, and `armcap process` end to end.
target_sources(daemon_pipeline PRIVATE marker_pipeline.cpp process_pipeline.cpp
                                       gravity_measurement.cpp)
target_link_libraries(daemon_pipeline PUBLIC algo_vision algo_calibration)
