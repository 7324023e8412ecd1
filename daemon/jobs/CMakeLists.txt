# daemon/jobs: see daemon/CMakeLists.txt
