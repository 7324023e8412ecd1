# tests/openni2: see tests/CMakeLists.txt
