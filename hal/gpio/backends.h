// Private to the GPIO libraries: the backend constructors createGpio() picks from.
#pragma once

#include <armcap/hal/gpio.h>

#include <memory>

namespace armcap::hal::detail {

std::unique_ptr<Gpio> makeGpioSim(const GpioConfig& config);
std::unique_ptr<Gpio> makeGpioNone();
/// Defined in hal/gpiod/gpio_gpiod.cpp, only when the build has libgpiod (ARMCAP_WITH_GPIOD).
std::unique_ptr<Gpio> makeGpioGpiod(const GpioConfig& config);

}  // namespace armcap::hal::detail
