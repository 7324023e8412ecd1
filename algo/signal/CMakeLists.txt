# algo/signal: see algo/CMakeLists.txt
