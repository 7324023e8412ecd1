# tests/hal: the camera HAL (recording format, replay, recorder) and the marker sheet.
armcap_test(test_hal_recording
  SOURCES test_recording.cpp
  LIBS hal_replay
  LABELS unit)
armcap_test(test_hal_replay
  SOURCES test_replay.cpp
  LIBS hal_replay opencv_core opencv_imgcodecs nlohmann_json::nlohmann_json
  LABELS golden)
armcap_test(test_hal_recorder
  SOURCES test_recorder.cpp
  LIBS hal_recorder hal_replay
  LABELS unit)
add_subdirectory(gpio)
