// Regressions of loadProcessConfig found while writing fuzz_process_config: values that were
// accepted silently and must be refused with a ProcessError naming the key.
#include <armcap/daemon/process_pipeline.h>

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace {

using armcap::daemon::ProcessError;
using armcap::daemon::ProcessSettings;

/// Loads text as a config file; returns the ProcessError message, or "" when it loaded.
std::string load(const std::string& text, ProcessSettings& settings) {
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() /
      ("armcap-process-config-" + std::to_string(::getpid()) + ".toml");
  {
    std::ofstream out(path);
    out << text;
  }
  std::string message;
  try {
    armcap::daemon::loadProcessConfig(path.string(), settings);
  } catch (const ProcessError& e) {
    message = e.what();
  }
  std::filesystem::remove(path);
  return message;
}

std::string load(const std::string& text) {
  ProcessSettings settings;
  return load(text, settings);
}

// positive() took inf: `resample_rate_hz = inf` reached the signal chain unchecked.
TEST(ProcessConfigRegression, InfiniteAndNanNumbersAreRefused) {
  for (const char* value : {"inf", "+inf", "-inf", "nan"}) {
    SCOPED_TRACE(value);
    EXPECT_NE(load(std::string("[pipeline]\nresample_rate_hz = ") + value + "\n")
                  .find("[pipeline] resample_rate_hz: expected a finite number"),
              std::string::npos);
    EXPECT_NE(load(std::string("[markers]\nsize_m = ") + value + "\n").find("[markers] size_m"),
              std::string::npos);
  }
}

// integer() narrowed int64 to int before the range check: 4294967298 became 2 and passed
// `filter_order >= 1`; -4294967295 became 1 and passed `shoulder_id >= 0`.
TEST(ProcessConfigRegression, IntegersBeyondIntAreRefusedNotWrapped) {
  ProcessSettings settings;
  const int orderBefore = settings.trajectory.signal.lowPass.order;
  EXPECT_NE(load("[pipeline]\nfilter_order = 4294967298\n", settings)
                .find("[pipeline] filter_order: out of range"),
            std::string::npos);
  EXPECT_EQ(settings.trajectory.signal.lowPass.order, orderBefore);
  EXPECT_NE(
      load("[markers]\nshoulder_id = -4294967295\n").find("[markers] shoulder_id: out of range"),
      std::string::npos);
}

// upper_arm_length_m / forearm_length_m took any number: negative and nan lengths reached
// the IK. 0 still means "estimate from the data".
TEST(ProcessConfigRegression, SegmentLengthsAreZeroOrPositive) {
  EXPECT_NE(load("[subject]\nupper_arm_length_m = -0.3\n").find("must be 0 (estimate) or positive"),
            std::string::npos);
  EXPECT_NE(load("[subject]\nforearm_length_m = nan\n").find("[subject] forearm_length_m"),
            std::string::npos);
  ProcessSettings settings;
  EXPECT_EQ(load("[subject]\nupper_arm_length_m = 0\nforearm_length_m = 0.35\n", settings), "");
  ASSERT_TRUE(settings.subject.upperArm_m.has_value());
  EXPECT_DOUBLE_EQ(*settings.subject.upperArm_m, 0.0);
  ASSERT_TRUE(settings.subject.forearm_m.has_value());
  EXPECT_NEAR(*settings.subject.forearm_m, 0.35, 1e-12);
}

// The limits still admit every value of config/armcapd.toml.
TEST(ProcessConfigRegression, TheShippedConfigStillLoads) {
  ProcessSettings settings;
  armcap::daemon::loadProcessConfig(
      std::string(ARMCAP_TEST_DATA_DIR) + "/../../config/armcapd.toml", settings);
  EXPECT_NEAR(settings.trajectory.signal.resample.rate_Hz, 30.0, 1e-12);
}

}  // namespace
