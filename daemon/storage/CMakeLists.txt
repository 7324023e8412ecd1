# daemon/storage: see daemon/CMakeLists.txt
