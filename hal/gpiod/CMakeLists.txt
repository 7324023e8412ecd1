# hal/gpiod: see hal/CMakeLists.txt
