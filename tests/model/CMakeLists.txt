# tests/model: see tests/CMakeLists.txt
