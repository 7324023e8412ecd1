// Regressions of loadProcessConfig found while writing fuzz_process_config: values that were
// accepted silently and must be refused with a ProcessError naming the key.
#include <armcap/daemon/settings.h>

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
                  .find("[pipeline] resample_rate_hz: expected a value in [1, 1000], got "),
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
                .find("[pipeline] filter_order: expected a value in [1, 8], got 4294967298"),
            std::string::npos);
  EXPECT_EQ(settings.trajectory.signal.lowPass.order, orderBefore);
  EXPECT_NE(
      load("[markers]\nshoulder_id = -4294967295\n").find("[markers] shoulder_id: expected a value in [0, 9999], got -4294967295"),
      std::string::npos);
}

// upper_arm_length_m / forearm_length_m took any number: negative and nan lengths reached
// the IK. 0 still means "estimate from the data".
TEST(ProcessConfigRegression, SegmentLengthsAreZeroOrPositive) {
  EXPECT_NE(load("[subject]\nupper_arm_length_m = -0.3\n").find("[subject] upper_arm_length_m: expected a value in [0, 1], got -0.3"),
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

// fuzz_process_config (CI, 2026-12-12): `filter_order = 1e300` made toml++ cast a double
// beyond int64 to int64 (undefined behaviour, UBSan value.h:1127). Integer keys take integer
// nodes only, so a float is refused by name before any conversion.
TEST(ProcessConfigRegression, FloatsForIntegerKeysAreRefusedBeforeConversion) {
  for (const char* value : {"1e300", "-1e300", "2.0", "2.5"}) {
    SCOPED_TRACE(value);
    EXPECT_NE(load(std::string("[pipeline]\nfilter_order = ") + value + "\n")
                  .find("[pipeline] filter_order: expected an integer"),
              std::string::npos);
  }
}

// No upper bounds: `roi_upsample = 2000000000` was accepted and asked OpenCV for a
// terabyte-sized ROI; `filter_order = 40` reached the filter design, which refuses it
// without naming the file. Each key now names its range.
TEST(ProcessConfigRegression, ValuesBeyondTheirRangeAreRefusedWithTheRange) {
  EXPECT_NE(load("[tracker]\nroi_upsample = 2000000000\n")
                .find("[tracker] roi_upsample: expected a value in [1, 8], got 2000000000"),
            std::string::npos);
  EXPECT_NE(load("[pipeline]\nfilter_order = 40\n")
                .find("[pipeline] filter_order: expected a value in [1, 8], got 40"),
            std::string::npos);
  EXPECT_NE(load("[pipeline]\nresample_rate_hz = 1e9\n")
                .find("[pipeline] resample_rate_hz: expected a value in [1, 1000], got 1e+09"),
            std::string::npos);
  EXPECT_NE(load("[subject]\nmass_kg = 5000\n").find("[subject] mass_kg: expected a value in [10, 300], got 5000"),
            std::string::npos);
  EXPECT_NE(load("[subject]\nupper_arm_length_m = 3\n")
                .find("[subject] upper_arm_length_m: expected a value in [0, 1], got 3"),
            std::string::npos);
  // The bounds themselves are accepted.
  EXPECT_EQ(load("[tracker]\nroi_upsample = 8\n[pipeline]\nfilter_order = 8\n"), "");
}

// The limits still admit every value of config/armcapd.toml.
TEST(ProcessConfigRegression, TheShippedConfigStillLoads) {
  ProcessSettings settings;
  armcap::daemon::loadProcessConfig(
      std::string(ARMCAP_TEST_DATA_DIR) + "/../../config/armcapd.toml", settings);
  EXPECT_NEAR(settings.trajectory.signal.resample.rate_Hz, 30.0, 1e-12);
}

}  // namespace
