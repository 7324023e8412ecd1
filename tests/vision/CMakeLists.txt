# tests/vision: see tests/CMakeLists.txt
