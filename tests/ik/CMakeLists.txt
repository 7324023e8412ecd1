# tests/ik: the constrained IK (algo_ik) and the trajectory stage (daemon_pipeline).
armcap_test(test_ik_roundtrip SOURCES test_ik_roundtrip.cpp LIBS algo_ik LABELS unit TIMEOUT 120)
# The objective's composition is internal to algo_ik (ik_problem.h), tested from its folder.
armcap_test(test_ik_objective SOURCES test_ik_objective.cpp LIBS algo_ik LABELS unit)
target_include_directories(test_ik_objective PRIVATE ${PROJECT_SOURCE_DIR}/algo/ik)
armcap_test(test_ik_windowed SOURCES test_ik_windowed.cpp LIBS algo_ik LABELS unit TIMEOUT 300)
armcap_test(test_ik_occlusion SOURCES test_ik_occlusion.cpp LIBS algo_ik LABELS unit TIMEOUT 120)
armcap_test(test_ik_constraints SOURCES test_ik_constraints.cpp LIBS algo_ik LABELS unit TIMEOUT 120)
armcap_test(test_ik_fast_movement SOURCES test_ik_fast_movement.cpp LIBS algo_ik algo_signal LABELS unit TIMEOUT 120)
armcap_test(test_ik_config SOURCES test_ik_config.cpp LIBS daemon_settings LABELS unit)
armcap_test(test_ik_vicon SOURCES test_ik_vicon.cpp LIBS daemon_pipeline daemon_formats LABELS golden TIMEOUT 120)
armcap_test(test_trajectory_stage SOURCES test_trajectory_stage.cpp
            LIBS daemon_pipeline daemon_formats algo_ik nlohmann_json::nlohmann_json LABELS unit TIMEOUT 120)
armcap_test(test_cmd_ik SOURCES test_cmd_ik.cpp
            LIBS daemon_formats algo_model nlohmann_json::nlohmann_json LABELS system TIMEOUT 120)
add_dependencies(test_cmd_ik armcap)
# armcap ik on armcap process's own markers.trc gives its angles; report.json's total.
add_test(NAME markers_trc_roundtrip
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/markers_trc_roundtrip.sh $<TARGET_FILE:armcap>)
set_tests_properties(markers_trc_roundtrip PROPERTIES LABELS golden TIMEOUT 300)
