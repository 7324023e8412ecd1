# hal/recorder: see hal/CMakeLists.txt
