# tests/daemon: see tests/CMakeLists.txt
