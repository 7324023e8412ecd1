# hal/sim: see hal/CMakeLists.txt
