# daemon/armcapd: see daemon/CMakeLists.txt
