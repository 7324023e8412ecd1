// Regressions of the configuration reader (daemon/system/settings.cpp) found by fuzz_config.
#include <armcap/daemon/settings.h>

#include <gtest/gtest.h>

#include <string>

namespace {

using armcap::daemon::formatSettings;
using armcap::daemon::parseSettings;

// fuzz_config, corpus/config/crash-check-config-backslash: `device = "1toff\\\\..."` parsed to
// a string with backslashes, and formatSettings (armcapd --check-config) wrote it back between
// quotes unescaped: its output was not the same configuration (or not TOML at all).
TEST(ConfigRegression, CheckConfigOutputEscapesStrings) {
  const std::string text =
      "[camera]\n"
      "device = \"C:\\\\dev\\\\kinect \\\"one\\\"\\ttab\\u0001\"\n"
      "[storage]\n"
      "state_dir = '/var/lib/armcap\\quoted'\n";
  const auto config = parseSettings(text, "escapes.toml").daemon;
  ASSERT_EQ(config.camera.device, "C:\\dev\\kinect \"one\"\ttab\x01");
  ASSERT_EQ(config.storage.stateDir, "/var/lib/armcap\\quoted");
  const std::string shown = formatSettings(parseSettings(text, "escapes.toml"));
  EXPECT_NE(shown.find("device = \"C:\\\\dev\\\\kinect \\\"one\\\"\\u0009tab\\u0001\""),
            std::string::npos)
      << shown;
  const auto again = parseSettings(shown, "check-config.toml");
  EXPECT_EQ(again.daemon.camera.device, config.camera.device);
  EXPECT_EQ(again.daemon.storage.stateDir, config.storage.stateDir);
  EXPECT_EQ(formatSettings(again), shown);
}

}  // namespace
