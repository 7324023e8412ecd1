# algo/eval: see algo/CMakeLists.txt
