# tests/pipeline: the marker stage on the simulated Kinect, and `armcap process` end to end
# against `armcap simulate` ground truth (the paper's Table I protocol, shortened).
armcap_test(test_marker_pipeline SOURCES test_marker_pipeline.cpp
  LIBS daemon_pipeline hal_sim LABELS golden TIMEOUT 200)
