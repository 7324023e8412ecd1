# tests/pipeline: the marker stage on the simulated Kinect, and `armcap process` end to end
# against `armcap simulate` ground truth (the paper's Table I protocol, shortened).
armcap_test(test_marker_pipeline SOURCES test_marker_pipeline.cpp
  LIBS daemon_pipeline hal_sim LABELS golden TIMEOUT 200)

# Runs the armcap binary (simulate, process, eval): build it first.
armcap_test(test_process_pipeline SOURCES test_process_accuracy.cpp
  LIBS nlohmann_json::nlohmann_json LABELS golden TIMEOUT 300)
add_dependencies(test_process_pipeline armcap)
