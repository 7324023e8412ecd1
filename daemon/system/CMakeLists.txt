# daemon/system: see daemon/CMakeLists.txt
