# daemon/api: see daemon/CMakeLists.txt
