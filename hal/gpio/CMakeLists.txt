# hal/gpio: the GPIO interface (button, LEDs), debounce, LED patterns, the sim and none
# backends and the factory. The gpiod backend (hal/gpiod) links itself in when built.
armcap_library(hal_gpio ROOT ${ARMCAP_HAL_INCLUDE}
  SOURCES gpio.cpp leds.cpp gpio_sim.cpp gpio_none.cpp
  PUBLIC hal_core)
