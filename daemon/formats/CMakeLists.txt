# daemon/formats: see daemon/CMakeLists.txt
