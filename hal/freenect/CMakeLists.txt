# hal/freenect: see hal/CMakeLists.txt
