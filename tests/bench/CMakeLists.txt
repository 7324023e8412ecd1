# tests/bench: see tests/CMakeLists.txt
