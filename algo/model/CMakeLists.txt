# algo/model: see algo/CMakeLists.txt
