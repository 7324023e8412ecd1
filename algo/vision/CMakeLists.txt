# algo/vision: see algo/CMakeLists.txt
