# hal/recorder: the CameraRecorder decorator, writing through hal_replay's RecordingWriter.
armcap_library(hal_recorder ROOT ${ARMCAP_HAL_INCLUDE}
  SOURCES camera_recorder.cpp
  PUBLIC hal_core hal_replay)
