# daemon/pipeline: see daemon/CMakeLists.txt
