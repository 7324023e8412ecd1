# algo/motion: see algo/CMakeLists.txt
