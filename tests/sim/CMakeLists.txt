# tests/sim: see tests/CMakeLists.txt
