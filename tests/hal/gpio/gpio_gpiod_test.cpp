// The gpiod backend without hardware: configuration errors and a missing chip named clearly.
#include <armcap/hal/gpio.h>

#include <gtest/gtest.h>

namespace armcap::hal {
namespace {

GpioConfig gpiodConfig(const std::string& chip) {
  GpioConfig config;
  config.backend = "gpiod";
  config.chip = chip;
  return config;
}

TEST(GpioGpiod, MissingChipIsNotFoundAndNamesTheChip) {
  // A name no machine has, so the test means the same on a Raspberry Pi.
  auto created = createGpio(gpiodConfig("gpiochip-armcap-missing"));
  ASSERT_TRUE(created) << created.status().message();
  const Status s = (*created)->open();
  EXPECT_EQ(s.code(), ErrorCode::NotFound) << s.message();
  EXPECT_EQ(s.message(),
            "gpiochip-armcap-missing: no such GPIO chip (is the device tree overlay loaded?)");
  EXPECT_EQ((*created)->eventFd(), -1);
  GpioEvents events;
  EXPECT_EQ((*created)->readEvents(events).code(), ErrorCode::InvalidState);
  EXPECT_EQ((*created)->setLeds({true, false, false, false}).code(), ErrorCode::InvalidState);
  (*created)->close();  // harmless when never opened
}

TEST(GpioGpiod, DescribeNamesChipAndLines) {
  auto created = createGpio(gpiodConfig("gpiochip0"));
  ASSERT_TRUE(created);
  EXPECT_EQ((*created)->describe(), "gpiod gpiochip0 (button 17 active-low, leds 22/23/24/25)");
}

TEST(GpioGpiod, TwoFunctionsOnOneLineAreRefusedNamingTheKey) {
  GpioConfig config = gpiodConfig("gpiochip0");
  config.ledFaultLine = config.buttonLine;
  const auto created = createGpio(config);
  ASSERT_FALSE(created);
  EXPECT_EQ(created.status().code(), ErrorCode::InvalidArgument);
  EXPECT_EQ(created.status().message(),
            "gpio.led_fault_line = 17: line already used by another function");
}

TEST(GpioGpiod, NegativeLineAndBadDebounceAreRefused) {
  GpioConfig config = gpiodConfig("gpiochip0");
  config.ledReadyLine = -1;
  EXPECT_EQ(createGpio(config).status().message(), "gpio.led_ready_line = -1: must be >= 0");
  config = gpiodConfig("gpiochip0");
  config.debounce_s = 5.0;
  EXPECT_EQ(createGpio(config).status().code(), ErrorCode::InvalidArgument);
}

}  // namespace
}  // namespace armcap::hal
