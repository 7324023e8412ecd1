# algo/ik: see algo/CMakeLists.txt
