# hal/gpio: see hal/CMakeLists.txt
