# tests/eval: see tests/CMakeLists.txt
