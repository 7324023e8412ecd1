// The gpiod backend on a real chip: ARMCAP_TEST_GPIOCHIP=gpiochip0 (and free lines) to run.
#include <armcap/hal/gpio.h>

#include <gtest/gtest.h>

#include <poll.h>

#include <cstdlib>
#include <string>

namespace armcap::hal {
namespace {

// Lines come from ARMCAP_TEST_GPIO_LINES="button,ready,recording,processing,fault"
// (default 17,22,23,24,25). With ARMCAP_TEST_GPIO_PRESS=1 the test waits 10 s for a press.
GpioConfig hardwareConfig(const char* chip) {
  GpioConfig config;
  config.backend = "gpiod";
  config.chip = chip;
  if (const char* lines = std::getenv("ARMCAP_TEST_GPIO_LINES")) {
    int* targets[] = {&config.buttonLine, &config.ledReadyLine, &config.ledRecordingLine,
                      &config.ledProcessingLine, &config.ledFaultLine};
    std::string text = lines;
    for (int i = 0; i < 5 && !text.empty(); ++i) {
      *targets[i] = std::stoi(text);
      const auto comma = text.find(',');
      text = comma == std::string::npos ? "" : text.substr(comma + 1);
    }
  }
  return config;
}

TEST(GpioGpiodHardware, OpensLinesDrivesLedsAndPollsTheButton) {
  const char* chip = std::getenv("ARMCAP_TEST_GPIOCHIP");
  if (!chip) GTEST_SKIP() << "no GPIO chip named: set ARMCAP_TEST_GPIOCHIP=gpiochip0 to run";
  auto created = createGpio(hardwareConfig(chip));
  ASSERT_TRUE(created) << created.status().message();
  Gpio& gpio = **created;
  const Status opened = gpio.open();
  if (opened.code() == ErrorCode::NotFound) GTEST_SKIP() << opened.message();
  ASSERT_TRUE(opened) << opened.message();
  EXPECT_GE(gpio.eventFd(), 0);
  ASSERT_TRUE(gpio.setLeds({true, true, true, true}));
  EXPECT_EQ(gpio.leds(), (LedLevels{true, true, true, true}));
  ASSERT_TRUE(gpio.setLeds({}));
  GpioEvents events;
  EXPECT_TRUE(gpio.readEvents(events));
  if (std::getenv("ARMCAP_TEST_GPIO_PRESS")) {
    pollfd fd{gpio.eventFd(), POLLIN, 0};
    ASSERT_GT(::poll(&fd, 1, 10000), 0) << "no button press within 10 s";
    EXPECT_TRUE(gpio.readEvents(events));
    EXPECT_GE(events.presses.size(), 1u);
  }
  gpio.close();
}

}  // namespace
}  // namespace armcap::hal
