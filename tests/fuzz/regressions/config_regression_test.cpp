// Regressions of armcapd's configuration (daemon/system/config.cpp) found by fuzz_config.
#include <armcap/daemon/config.h>

#include <gtest/gtest.h>

#include <string>

namespace {

using armcap::daemon::formatConfig;
using armcap::daemon::parseConfig;

// fuzz_config, corpus/config/crash-check-config-backslash: `device = "1toff\\\\..."` parsed to
// a string with backslashes, and formatConfig (armcapd --check-config) wrote it back between
// quotes unescaped: its output was not the same configuration (or not TOML at all).
TEST(ConfigRegression, CheckConfigOutputEscapesStrings) {
  const std::string text =
      "[camera]\n"
      "device = \"C:\\\\dev\\\\kinect \\\"one\\\"\\ttab\\u0001\"\n"
      "[storage]\n"
      "state_dir = '/var/lib/armcap\\quoted'\n";
  const auto config = parseConfig(text, "escapes.toml");
  ASSERT_EQ(config.camera.device, "C:\\dev\\kinect \"one\"\ttab\x01");
  ASSERT_EQ(config.storage.stateDir, "/var/lib/armcap\\quoted");
  const std::string shown = formatConfig(config);
  EXPECT_NE(shown.find("device = \"C:\\\\dev\\\\kinect \\\"one\\\"\\u0009tab\\u0001\""),
            std::string::npos)
      << shown;
  const auto again = parseConfig(shown, "check-config.toml");
  EXPECT_EQ(again.camera.device, config.camera.device);
  EXPECT_EQ(again.storage.stateDir, config.storage.stateDir);
  EXPECT_EQ(formatConfig(again), shown);
}

}  // namespace
