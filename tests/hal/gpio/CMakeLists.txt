# tests/hal/gpio: button debounce, LED patterns, GPIO factory, sim backend, gpiod backend.
armcap_test(test_hal_gpio
  SOURCES gpio_debounce_test.cpp gpio_leds_test.cpp gpio_sim_test.cpp
  LIBS hal_gpio
  LABELS unit)
if(ARMCAP_WITH_GPIOD)
  armcap_test(test_hal_gpiod
    SOURCES gpio_gpiod_test.cpp
    LIBS hal_gpio
    LABELS unit)
  armcap_test(test_hal_gpiod_hardware
    SOURCES gpio_gpiod_hardware_test.cpp
    LIBS hal_gpio
    LABELS hardware)
endif()
