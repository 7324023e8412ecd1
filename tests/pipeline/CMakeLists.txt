# tests/pipeline: see tests/CMakeLists.txt
