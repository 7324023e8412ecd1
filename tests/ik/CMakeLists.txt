# tests/ik: see tests/CMakeLists.txt
