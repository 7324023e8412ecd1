# tests/signal: see tests/CMakeLists.txt
