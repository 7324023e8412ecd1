# hal/replay: see hal/CMakeLists.txt
