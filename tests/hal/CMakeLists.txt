# tests/hal: see tests/CMakeLists.txt
