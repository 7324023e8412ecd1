# hal/gpiod: the libgpiod 1.6 backend (hal_gpiod). Built when ARMCAP_WITH_GPIOD found
# libgpiodcxx; it then joins the factory in hal_gpio (createGpio's "gpiod").
if(ARMCAP_WITH_GPIOD)
  armcap_library(hal_gpiod ROOT ${ARMCAP_HAL_INCLUDE}
    SOURCES gpio_gpiod.cpp
    PUBLIC hal_gpio
    PRIVATE PkgConfig::GPIOD)
  # The factory in hal_gpio calls detail::makeGpioGpiod(): a deliberate static-library cycle
  # (CMake repeats both on the link line), so that users link hal_gpio alone.
  target_link_libraries(hal_gpio PRIVATE hal_gpiod)
  target_compile_definitions(hal_gpio PRIVATE ARMCAP_HAVE_GPIOD=1)
endif()
