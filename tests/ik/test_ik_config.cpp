// The [ik] table (joint ranges, velocity and torque limits) as armcapd, `armcap process
// --config` and `armcap ik --config` read it (loadProcessConfig, the key table of settings.h).
#include <armcap/daemon/settings.h>

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace armcap {
namespace {

using algo::deg2rad;

/// Loads text as a config file into settings; the ProcessError message, or "" when it loaded.
std::string load(const std::string& text, daemon::ProcessSettings& settings) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() /
                                     ("armcap-ik-config-" + std::to_string(::getpid()) + ".toml");
  std::ofstream(path) << text;
  std::string message;
  try {
    daemon::loadProcessConfig(path.string(), settings);
  } catch (const daemon::ProcessError& e) {
    message = e.what();
  }
  std::filesystem::remove(path);
  return message;
}

TEST(IkConfig, DefaultsAreKinematicsMdsAndTheShippedFileSaysTheSame) {
  const algo::IkSettings defaults;
  EXPECT_NEAR(defaults.minAngle_rad[2], deg2rad(-135), 1e-12);  // θ3: algo/kinematics.md
  EXPECT_NEAR(defaults.maxAngle_rad[2], deg2rad(135), 1e-12);
  daemon::ProcessSettings shipped;
  ASSERT_EQ(load("", shipped), "");
  daemon::loadProcessConfig(std::string(ARMCAP_TEST_DATA_DIR) + "/../../config/armcapd.toml",
                            shipped);
  const algo::IkSettings& ik = shipped.trajectory.ik;
  for (int j = 0; j < 4; ++j) {
    EXPECT_NEAR(ik.minAngle_rad[j], defaults.minAngle_rad[j], 1e-12) << j;
    EXPECT_NEAR(ik.maxAngle_rad[j], defaults.maxAngle_rad[j], 1e-12) << j;
  }
  EXPECT_NEAR(ik.maxJointVelocity_radps, defaults.maxJointVelocity_radps, 1e-12);
  EXPECT_EQ(ik.raiseVelocityLimitWhenExceeded, defaults.raiseVelocityLimitWhenExceeded);
  EXPECT_NEAR(ik.maxJointTorque_Nm, defaults.maxJointTorque_Nm, 1e-12);
  EXPECT_EQ(ik.enforceTorqueLimit, defaults.enforceTorqueLimit);
}

TEST(IkConfig, EveryKeyIsReadInItsUnits) {
  daemon::ProcessSettings s;
  ASSERT_EQ(load("[ik]\nflexion_range_deg = [-30, 170.5]\nabduction_range_deg = [-10.0, 120]\n"
                 "rotation_range_deg = [-100, 110]\nelbow_range_deg = [0, 145]\n"
                 "max_velocity_deg_s = 400\nraise_velocity_limit = false\n"
                 "max_torque_nm = 50.5\nenforce_torque_limit = false\n",
                 s),
            "");
  const algo::IkSettings& ik = s.trajectory.ik;
  EXPECT_NEAR(ik.minAngle_rad[0], deg2rad(-30), 1e-12);
  EXPECT_NEAR(ik.maxAngle_rad[0], deg2rad(170.5), 1e-12);
  EXPECT_NEAR(ik.minAngle_rad[1], deg2rad(-10), 1e-12);
  EXPECT_NEAR(ik.maxAngle_rad[1], deg2rad(120), 1e-12);
  EXPECT_NEAR(ik.minAngle_rad[2], deg2rad(-100), 1e-12);
  EXPECT_NEAR(ik.maxAngle_rad[2], deg2rad(110), 1e-12);
  EXPECT_NEAR(ik.maxAngle_rad[3], deg2rad(145), 1e-12);
  EXPECT_NEAR(ik.maxJointVelocity_radps, deg2rad(400), 1e-12);
  EXPECT_FALSE(ik.raiseVelocityLimitWhenExceeded);
  EXPECT_NEAR(ik.maxJointTorque_Nm, 50.5, 1e-12);
  EXPECT_FALSE(ik.enforceTorqueLimit);
}

TEST(IkConfig, BadValuesAreOneLineNamingFileLineAndKey) {
  daemon::ProcessSettings s;
  const std::pair<const char*, const char*> cases[] = {
      {"[ik]\nmax_velocity_deg_s = 0\n", ":2: [ik] max_velocity_deg_s: expected a value in (0, 10000], got 0"},
      {"[ik]\nmax_velocity_deg_s = inf\n", "[ik] max_velocity_deg_s: expected a value in (0, 10000], got inf"},
      {"[ik]\nmax_torque_nm = 1e6\n", "[ik] max_torque_nm: expected a value in (0, 10000], got 1e+06"},
      {"[ik]\nrotation_range_deg = [135, -135]\n", "[ik] rotation_range_deg: expected min < max"},
      {"[ik]\nelbow_range_deg = [0, 400]\n", "[ik] elbow_range_deg: expected min < max, both in [-360, 360], got [0, 400]"},
      {"[ik]\nelbow_range_deg = 150\n", "[ik] elbow_range_deg: expected [min, max] in deg, got 150"},
      {"[ik]\nflexion_range_deg = [0, 1, 2]\n", "expected [min, max]"},
      {"[ik]\nabduction_range_deg = [\"a\", 1]\n", "expected [min, max]"},
      {"[ik]\nraise_velocity_limit = 1\n", "[ik] raise_velocity_limit: expected true or false"},
      {"[ik]\nmax_velocity = 90\n", ":2: [ik] max_velocity: unknown key"},
      {"ik = 3\n", ":1: ik: expected a table [ik]"},
  };
  for (const auto& [text, expected] : cases) {
    const std::string message = load(text, s);
    EXPECT_NE(message.find(expected), std::string::npos) << text << " -> " << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
}

}  // namespace
}  // namespace armcap
