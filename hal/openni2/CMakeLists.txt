# hal/openni2: see hal/CMakeLists.txt
