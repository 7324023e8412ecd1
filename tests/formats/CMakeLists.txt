# tests/formats: see tests/CMakeLists.txt
