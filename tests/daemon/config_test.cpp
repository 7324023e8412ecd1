// Tests of armcapd.toml parsing: defaults, every key, and one error line per bad input
// (`FILE:LINE: [table] key: what`; without LINE for a key the file lacks).
#include <armcap/daemon/settings.h>

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

using armcap::daemon::ConfigError;
using armcap::daemon::DaemonConfig;
using armcap::daemon::formatSettings;
using armcap::daemon::parseConfig;
using armcap::daemon::parseSettings;
using armcap::daemon::Settings;

namespace {

// The message of the ConfigError that text raises, or "" if it parses.
std::string errorOf(const std::string& text) {
  try {
    parseConfig(text, "armcapd.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Config, EmptyFileGivesDocumentedDefaults) {
  const DaemonConfig c = parseConfig("", "armcapd.toml");
  EXPECT_EQ(c.camera.backend, "openni2");
  EXPECT_EQ(c.gpio.backend, "gpiod");
  EXPECT_EQ(c.storage.stateDir, "/var/lib/armcap");
  EXPECT_EQ(c.api.listen, "127.0.0.1:8080");
  EXPECT_EQ(c.jobs.schedule, "01:00-05:00");
  EXPECT_FALSE(c.jobs.window.immediate);
  EXPECT_EQ(c.jobs.window.start_min, 60);
  EXPECT_EQ(c.jobs.window.end_min, 300);
  EXPECT_DOUBLE_EQ(c.session.maxDuration_s, 900);
  EXPECT_FALSE(c.session.keepRecording);
  EXPECT_EQ(c.subject.side, "right");
  EXPECT_EQ(c.databasePath(), "/var/lib/armcap/armcap.db");
  EXPECT_EQ(c.recordingsPath(), "/var/lib/armcap/recordings");
}

TEST(Config, ReadsEveryTable) {
  const DaemonConfig c = parseConfig(R"(
[camera]
backend = "sim"
seed = 7
side = "left"
reconnect_interval_s = 1
[gpio]
backend = "sim"
control = "/tmp/x/control"
[storage]
state_dir = "/tmp/state"
batch_interval_s = 0.25
[api]
listen = "0.0.0.0:0"
[jobs]
schedule = "immediate"
max_tries = 5
[session]
max_duration_s = 20.5
keep_recording = true
[subject]
upper_arm_length_m = 0.3
mass_kg = 80
sex = "female"
[pipeline]
filter_cutoff_hz = 5
[log]
level = "debug"
)",
                                     "armcapd.toml");
  EXPECT_EQ(c.camera.backend, "sim");
  EXPECT_EQ(c.camera.seed, 7);
  EXPECT_EQ(c.camera.side, "left");
  EXPECT_DOUBLE_EQ(c.camera.reconnectInterval_s, 1.0);  // an integer is accepted for a number
  EXPECT_EQ(c.gpio.control, "/tmp/x/control");
  EXPECT_EQ(c.databasePath(), "/tmp/state/armcap.db");
  EXPECT_DOUBLE_EQ(c.storage.batchInterval_s, 0.25);
  EXPECT_EQ(c.api.listen, "0.0.0.0:0");
  EXPECT_TRUE(c.jobs.window.immediate);
  EXPECT_EQ(c.jobs.maxTries, 5);
  EXPECT_DOUBLE_EQ(c.session.maxDuration_s, 20.5);
  EXPECT_TRUE(c.session.keepRecording);
  EXPECT_DOUBLE_EQ(c.subject.upperArmLength_m, 0.3);
  EXPECT_DOUBLE_EQ(c.subject.mass_kg, 80);
  EXPECT_EQ(c.subject.sex, "female");
  EXPECT_DOUBLE_EQ(parseSettings("[pipeline]\nfilter_cutoff_hz = 5\n", "armcapd.toml")
                       .processing.trajectory.signal.lowPass.cutoff_Hz,
                   5);  // the processing tables fill the pipeline's own structs
  EXPECT_EQ(c.log.level, "debug");
}

TEST(Config, BadScheduleNamesKeyAndValue) {
  EXPECT_EQ(errorOf("[jobs]\nschedule = \"1am\"\n"),
            "armcapd.toml:2: [jobs] schedule: expected \"HH:MM-HH:MM\" or \"immediate\", got "
            "\"1am\"");
  EXPECT_NE(errorOf("[jobs]\nschedule = \"25:00-05:00\"\n"), "");
  EXPECT_NE(errorOf("[jobs]\nschedule = \"01:60-05:00\"\n"), "");
  EXPECT_NE(errorOf("[jobs]\nschedule = \"01:00-01:00\"\n"), "");
  EXPECT_NE(errorOf("[jobs]\nschedule = \"01:00 05:00\"\n"), "");
}

TEST(Config, SimulatedMountingAndCalibrationSheet) {
  const DaemonConfig c = parseConfig(
      "[camera]\nbackend = \"sim\"\ntilt_deg = 22\nturn_deg = -4.5\nroll_deg = 1\n"
      "hide_mounting = true\nsheet_yaw_deg = 3\nsheet_lean_deg = -1\n",
      "armcapd.toml");
  EXPECT_DOUBLE_EQ(c.camera.tiltDeg, 22);
  EXPECT_DOUBLE_EQ(c.camera.turnDeg, -4.5);
  EXPECT_DOUBLE_EQ(c.camera.rollDeg, 1);
  EXPECT_TRUE(c.camera.hideMounting);
  EXPECT_DOUBLE_EQ(c.camera.sheetYawDeg, 3);
  EXPECT_DOUBLE_EQ(c.camera.sheetLeanDeg, -1);
  const DaemonConfig defaults = parseConfig("", "armcapd.toml");
  EXPECT_DOUBLE_EQ(defaults.camera.tiltDeg, 15);  // the simulator's default mounting
  EXPECT_FALSE(defaults.camera.hideMounting);
}

TEST(Config, EveryKindOfErrorIsOneLineNamingTheKey) {
  EXPECT_EQ(errorOf("[camera]\nbackend = \"kinect\"\n"),
            "armcapd.toml:2: [camera] backend: expected \"openni2\" | \"freenect\" | \"replay\" | "
            "\"sim\", got \"kinect\"");
  EXPECT_EQ(errorOf("[camera]\nbakend = \"sim\"\n"), "armcapd.toml:2: [camera] bakend: unknown key");
  EXPECT_EQ(errorOf("[camera]\nturn_deg = 40\n"),
            "armcapd.toml:2: [camera] turn_deg: expected a value in [-30, 30], got 40");
  EXPECT_EQ(errorOf("[cameras]\n"), "armcapd.toml:1: [cameras]: unknown table");
  EXPECT_EQ(errorOf("camera = 3\n"), "armcapd.toml:1: camera: expected a table [camera]");
  EXPECT_EQ(errorOf("[session]\nmax_duration_s = \"long\"\n"),
            "armcapd.toml:2: [session] max_duration_s: expected a number, got \"long\"");
  EXPECT_EQ(errorOf("[session]\nmax_duration_s = -5\n"),
            "armcapd.toml:2: [session] max_duration_s: expected a value in [1, 86400], got -5");
  EXPECT_EQ(errorOf("[session]\nkeep_recording = 1\n"),
            "armcapd.toml:2: [session] keep_recording: expected true or false, got 1");
  EXPECT_EQ(errorOf("[jobs]\nmax_tries = 2.5\n"),
            "armcapd.toml:2: [jobs] max_tries: expected an integer, got 2.5");
  EXPECT_EQ(errorOf("[api]\nlisten = \"localhost\"\n"),
            "armcapd.toml:2: [api] listen: expected \"ADDRESS:PORT\", got \"localhost\"");
  EXPECT_EQ(errorOf("[api]\nlisten = \"127.0.0.1:70000\"\n"),
            "armcapd.toml:2: [api] listen: port \"70000\" is not a number in 0-65535 (0 picks a "
            "free port)");
  EXPECT_EQ(errorOf("[api]\ntls_cert = \"/c.pem\"\n"),
            "armcapd.toml: [api] tls_key: tls_cert and tls_key must be set together");
  EXPECT_EQ(errorOf("[camera]\nbackend = \"replay\"\n"),
            "armcapd.toml: [camera] path: backend \"replay\" needs path = \"DIR\" (a recording)");
  EXPECT_EQ(errorOf("[gpio]\nbackend = \"sim\"\n"),
            "armcapd.toml: [gpio] control: backend \"sim\" needs control = \"PATH\" (a FIFO)");
  EXPECT_EQ(errorOf("[camera]\nbackend = \"freenect\"\ndevice = \"1d27/0601@2/5\"\n"),
            "armcapd.toml:3: [camera] device: backend \"freenect\" takes a device index \"0\" .. "
            "\"999\" (or \"\" = the first), got \"1d27/0601@2/5\"");
  EXPECT_NE(errorOf("[camera]\nbackend = \"freenect\"\ndevice = \"-1\"\n"), "");
  EXPECT_NE(errorOf("[camera]\nbackend = \"freenect\"\ndevice = \"1000\"\n"), "");
  EXPECT_EQ(errorOf("[camera]\nbackend = \"freenect\"\ndevice = \"1\"\n"), "");
  EXPECT_EQ(errorOf("[camera]\nbackend = \"openni2\"\ndevice = \"1d27/0601@2/5\"\n"), "");
  // subject 0 passed the check and start-up then failed to build the sim camera's scene.
  EXPECT_EQ(errorOf("[camera]\nsubject = 0\n"),
            "armcapd.toml:2: [camera] subject: expected a value in [1, 1e+06], got 0");
  EXPECT_EQ(errorOf("[storage]\nbatch_interval_s = 2\n"),
            "armcapd.toml:2: [storage] batch_interval_s: expected a value in [0.01, 1], got 2");
  EXPECT_EQ(errorOf("[subject]\nside = \"both\"\n"),
            "armcapd.toml:2: [subject] side: expected \"right\" | \"left\", got \"both\"");
  EXPECT_EQ(errorOf("[pipeline]\nfilter_cutoff_hz = 20\n"),
            "armcapd.toml:2: [pipeline] filter_cutoff_hz: must be below half of resample_rate_hz "
            "(Nyquist)");
  EXPECT_EQ(errorOf("[log]\nlevel = \"loud\"\n"),
            "armcapd.toml:2: [log] level: expected \"error\" | \"warning\" | \"info\" | \"debug\", "
            "got \"loud\"");
  // TOML syntax errors carry the line number.
  EXPECT_EQ(errorOf("[jobs]\nschedule = \n").rfind("armcapd.toml:2: ", 0), 0u);
}

// Caught in review: `listen = "not an address:8080"` passed --check-config and the daemon
// then ran without its API. The address's form is checked at load; whether it binds or
// resolves is the API's start.
TEST(Config, ListenAddressFormIsCheckedAtLoad) {
  auto listenError = [](const std::string& listen) {
    return errorOf("[api]\nlisten = \"" + listen + "\"\n");
  };
  for (const char* good : {"127.0.0.1:8080", "0.0.0.0:0", "255.255.255.255:65535", "[::1]:8080",
                           "[::]:0", "[fe80::1:2]:443", "localhost:8080", "box.local:80",
                           "armcap-1.clinic.example.org:8443", "a:1"})
    EXPECT_EQ(listenError(good), "") << good;
  EXPECT_EQ(listenError("not an address:8080"),
            "armcapd.toml:2: [api] listen: address \"not an address\" is not an IPv4 address, a "
            "bracketed IPv6 address or a host name");
  EXPECT_EQ(listenError("10.0.0.300:80"),
            "armcapd.toml:2: [api] listen: address \"10.0.0.300\" is not an IPv4 address, a "
            "bracketed IPv6 address or a host name");
  EXPECT_EQ(listenError("::1:8080"),
            "armcapd.toml:2: [api] listen: address \"::1\": an IPv6 address goes in brackets, as "
            "in \"[::1]:8080\"");
  EXPECT_EQ(listenError("[::g]:8080"),
            "armcapd.toml:2: [api] listen: address \"[::g]\" is not a bracketed IPv6 address such "
            "as \"[::1]\"");
  EXPECT_EQ(listenError("[::1]"),
            "armcapd.toml:2: [api] listen: expected \"ADDRESS:PORT\", got \"[::1]\"");
  EXPECT_EQ(listenError(":8080"),
            "armcapd.toml:2: [api] listen: expected \"ADDRESS:PORT\", got \":8080\"");
  EXPECT_EQ(listenError("127.0.0.1:"),
            "armcapd.toml:2: [api] listen: port \"\" is not a number in 0-65535 (0 picks a free "
            "port)");
  EXPECT_EQ(listenError("127.0.0.1:-1"),
            "armcapd.toml:2: [api] listen: port \"-1\" is not a number in 0-65535 (0 picks a free "
            "port)");
  // Host-name syntax: labels of 1-63 letters, digits and hyphens, no hyphen at either end,
  // the last label not all digits (a mistyped IPv4 address), 253 characters in all.
  for (const char* bad :
       {"-box:80", "box-:80", "a..b:80", "box.:80", "1.2.3:80", "box_1:80", "b\u00e9:80"})
    EXPECT_NE(listenError(bad), "") << bad;
  EXPECT_NE(listenError(std::string(64, 'a') + ":80"), "");
  EXPECT_EQ(listenError(std::string(63, 'a') + ":80"), "");
  std::string longName;
  while (longName.size() < 250) longName += std::string(9, 'a') + ".";
  longName += "abcd";  // 254 characters
  EXPECT_NE(listenError(longName + ":80"), "");
  EXPECT_EQ(listenError(longName.substr(1) + ":80"), "");  // 253
}

// Both TLS files or neither, at load; that they exist is the API's start (it retries), so a
// certificate installed after the daemon is not a configuration error.
TEST(Config, TlsFilesAreSetTogetherButNeedNotExistAtLoad) {
  EXPECT_EQ(errorOf("[api]\ntls_key = \"/k.pem\"\n"),
            "armcapd.toml: [api] tls_cert: tls_cert and tls_key must be set together");
  const DaemonConfig c = parseConfig(
      "[api]\ntls_cert = \"/nonexistent/c.pem\"\ntls_key = \"/nonexistent/k.pem\"\n"
      "token_file = \"/nonexistent/folder/api.token\"\n",
      "armcapd.toml");
  EXPECT_EQ(c.api.tlsCert, "/nonexistent/c.pem");
  EXPECT_EQ(c.api.tlsKey, "/nonexistent/k.pem");
  EXPECT_EQ(c.api.tokenFile, "/nonexistent/folder/api.token");
}

// tls = "self-signed" makes its own files: naming others beside it is a contradiction.
TEST(Config, SelfSignedTlsTakesNoFiles) {
  EXPECT_EQ(parseConfig("[api]\ntls = \"self-signed\"\n", "armcapd.toml").api.tls, "self-signed");
  EXPECT_EQ(DaemonConfig{}.api.tls, "files");
  EXPECT_EQ(errorOf("[api]\ntls = \"self-signed\"\ntls_cert = \"/c.pem\"\ntls_key = \"/k.pem\"\n"),
            "armcapd.toml:2: [api] tls: \"self-signed\" makes its own key and certificate in "
            "STATE_DIR: leave tls_cert and tls_key empty (or use tls = \"files\" with them)");
  EXPECT_NE(errorOf("[api]\ntls = \"yes\"\n"), "");
}

TEST(Config, MissingFileIsAnError) {
  try {
    armcap::daemon::loadConfig("/nonexistent/armcapd.toml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/armcapd.toml: cannot read the configuration file");
  }
}

TEST(Config, FormattedConfigParsesBackToTheSameSettings) {
  const Settings c = parseSettings(
      "[jobs]\nschedule = \"22:30-02:00\"\n[camera]\nbackend = \"sim\"\n", "a.toml");
  const std::string text = formatSettings(c);
  const Settings again = parseSettings(text, "formatted.toml");
  EXPECT_EQ(formatSettings(again), text);
  EXPECT_NE(text.find("schedule = \"22:30-02:00\""), std::string::npos);
}

TEST(Config, ShippedConfigFileParses) {
  const std::string path = std::string(ARMCAP_TEST_DATA_DIR) + "/../../config/armcapd.toml";
  const Settings c = armcap::daemon::loadSettings(path);
  // The shipped file documents the defaults: it must equal an empty file.
  EXPECT_EQ(formatSettings(c), formatSettings(parseSettings("", "empty.toml")));
}

TEST(ScheduleWindow, InsideAndWrapping) {
  using armcap::daemon::parseScheduleWindow;
  const auto night = parseScheduleWindow("01:00-05:00");
  EXPECT_FALSE(night.contains(59));
  EXPECT_TRUE(night.contains(60));
  EXPECT_TRUE(night.contains(299));
  EXPECT_FALSE(night.contains(300));
  const auto wrap = parseScheduleWindow("22:00-02:00");
  EXPECT_TRUE(wrap.contains(22 * 60));
  EXPECT_TRUE(wrap.contains(23 * 60 + 59));
  EXPECT_TRUE(wrap.contains(0));
  EXPECT_TRUE(wrap.contains(119));
  EXPECT_FALSE(wrap.contains(120));
  EXPECT_FALSE(wrap.contains(21 * 60 + 59));
  EXPECT_TRUE(parseScheduleWindow("immediate").contains(12 * 60));
  EXPECT_EQ(parseScheduleWindow("20:00-24:00").end_min, 0);
  EXPECT_TRUE(parseScheduleWindow("20:00-24:00").contains(23 * 60 + 59));
}

TEST(Config, LiveKeysApplyAndOthersAreReported) {
  Settings running = parseSettings("", "a.toml");
  const Settings fresh = parseSettings(
      "[jobs]\nschedule = \"immediate\"\n[camera]\nbackend = \"sim\"\n[session]\nmax_duration_s "
      "= 60\n",
      "b.toml");
  const std::string restart = armcap::daemon::applyLiveSettings(running, fresh);
  EXPECT_TRUE(running.daemon.jobs.window.immediate);
  EXPECT_DOUBLE_EQ(running.daemon.session.maxDuration_s, 60);
  EXPECT_EQ(running.daemon.camera.backend, "openni2");  // needs a restart
  EXPECT_EQ(restart, "[camera]");
}

namespace {

std::string fileText(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

}  // namespace

// daemon/daemon.md holds `armcapd --print-keys`' rows, and config/armcapd.toml shows every
// key in its table: a key added to the table and not documented fails here.
TEST(SettingKeys, DaemonMdAndTheShippedFileShowEveryKey) {
  const std::string repo = std::string(ARMCAP_TEST_DATA_DIR) + "/../..";
  const std::string daemonMd = fileText(repo + "/daemon/daemon.md");
  const std::string shipped = fileText(repo + "/config/armcapd.toml");
  ASSERT_FALSE(daemonMd.empty());
  ASSERT_FALSE(shipped.empty());
  std::istringstream rows(armcap::daemon::formatSettingKeys());
  int rowCount = 0;
  for (std::string row; std::getline(rows, row); ++rowCount)
    EXPECT_NE(daemonMd.find(row + "\n"), std::string::npos) << "daemon/daemon.md lacks " << row;
  EXPECT_EQ(rowCount, 2 + static_cast<int>(armcap::daemon::settingKeys().size()));
  for (const armcap::daemon::SettingKey& key : armcap::daemon::settingKeys()) {
    const size_t table = shipped.find("\n[" + key.table + "]");
    ASSERT_NE(table, std::string::npos) << key.table;
    const size_t next = shipped.find("\n[", table + 1);
    const size_t line = shipped.find("\n" + key.name + " = ", table);
    EXPECT_TRUE(line != std::string::npos && line < next)
        << "config/armcapd.toml: [" << key.table << "] lacks " << key.name;
  }
}

TEST(SettingKeys, EveryKeyHasItsDescription) {
  for (const armcap::daemon::SettingKey& key : armcap::daemon::settingKeys()) {
    SCOPED_TRACE(key.table + "." + key.name);
    EXPECT_FALSE(key.meaning.empty());
    EXPECT_FALSE(key.defaultValue.empty());
    if (key.type == "number" || key.type == "integer" || key.type == "choice")
      EXPECT_FALSE(key.range.empty());
    // A default lies in its own range: the empty file is valid.
    EXPECT_EQ(errorOf("[" + key.table + "]\n" + key.name + " = " + key.defaultValue + "\n"), "");
  }
}

// The processing tables, read by the same table: every kind of key in its units, and the
// printed settings read back to the same values.
TEST(Settings, ProcessingTablesFillThePipelinesStructsAndPrintBack) {
  const Settings s = parseSettings(R"(
[subject]
side = "left"
mass_kg = 62.5
[pipeline]
resample_rate_hz = 25
max_gap_s = 0.4
filter_order = 4
[ik]
elbow_range_deg = [5, 140]
max_velocity_deg_s = 180
enforce_torque_limit = false
[markers]
hand_id = 7
size_m = 0.04
[tracker]
roi_upsample = 3
[depth]
sampling = "median"
)",
                                   "armcapd.toml");
  const armcap::daemon::ProcessSettings& p = s.processing;
  EXPECT_EQ(s.daemon.subject.side, "left");
  ASSERT_TRUE(p.subject.side.has_value());
  EXPECT_EQ(*p.subject.side, armcap::algo::Side::Left);
  ASSERT_TRUE(p.subject.mass_kg.has_value());
  EXPECT_DOUBLE_EQ(*p.subject.mass_kg, 62.5);
  EXPECT_FALSE(p.subject.height_m.has_value());  // absent: under subject.json, not set
  EXPECT_DOUBLE_EQ(p.trajectory.signal.resample.rate_Hz, 25);
  EXPECT_EQ(p.trajectory.signal.gapFill.maxGap_samples, 10);  // 0.4 s at 25 Hz
  EXPECT_EQ(p.trajectory.signal.lowPass.order, 4);
  EXPECT_NEAR(p.trajectory.ik.minAngle_rad[3], armcap::algo::deg2rad(5), 1e-12);
  EXPECT_NEAR(p.trajectory.ik.maxAngle_rad[3], armcap::algo::deg2rad(140), 1e-12);
  EXPECT_NEAR(p.trajectory.ik.maxJointVelocity_radps, armcap::algo::deg2rad(180), 1e-12);
  EXPECT_FALSE(p.trajectory.ik.enforceTorqueLimit);
  EXPECT_EQ(p.markers.tracker.markers.handId, 7);
  EXPECT_DOUBLE_EQ(p.markers.tracker.markers.markerSize_m, 0.04);
  EXPECT_EQ(p.markers.tracker.roiUpsample, 3);
  EXPECT_EQ(p.markers.depth.sampling, armcap::algo::DepthSampling::QuadMedian);

  const std::string shown = formatSettings(s);
  EXPECT_NE(shown.find("\nmax_gap_s = 0.4\n"), std::string::npos) << shown;
  EXPECT_NE(shown.find("\nelbow_range_deg = [5.0, 140.0]\n"), std::string::npos) << shown;
  const Settings again = parseSettings(shown, "check-config.toml");
  EXPECT_EQ(formatSettings(again), shown);
  EXPECT_EQ(again.processing.trajectory.signal.gapFill.maxGap_samples, 10);
  EXPECT_NEAR(again.processing.trajectory.ik.maxJointVelocity_radps,
              armcap::algo::deg2rad(180), 1e-12);
  EXPECT_EQ(again.processing.markers.depth.sampling, armcap::algo::DepthSampling::QuadMedian);
  // Errors in the processing tables have the same form as the daemon's.
  EXPECT_EQ(errorOf("[tracker]\n\nroi_upsample = 9\n"),
            "armcapd.toml:3: [tracker] roi_upsample: expected a value in [1, 8], got 9");
  EXPECT_EQ(errorOf("[depth]\nsampling = \"mean\"\n"),
            "armcapd.toml:2: [depth] sampling: expected \"plane\" | \"median\" | \"paper\", got "
            "\"mean\"");
}

// SIGHUP's split comes from each key's flag: a restart key of a table with live keys is named
// alone; live keys of every table are copied, [subject]'s "given in the file" included.
TEST(Settings, LiveKeysOfEveryTableApplyAndRestartKeysAreNamed) {
  Settings running = parseSettings("[subject]\nmass_kg = 90\n", "a.toml");
  const Settings fresh = parseSettings(
      "[session]\nkeep_recording = true\nmax_duration_s = 30\n[ik]\nmax_torque_nm = 40\n"
      "[tracker]\nmax_features = 12\n[gpio]\ndebounce_s = 0.05\n[api]\nmax_connections = 64\n",
      "b.toml");
  const std::string restart = armcap::daemon::applyLiveSettings(running, fresh);
  EXPECT_EQ(restart, "[gpio], [api], session.keep_recording");
  EXPECT_FALSE(running.daemon.session.keepRecording);
  EXPECT_DOUBLE_EQ(running.daemon.session.maxDuration_s, 30);
  EXPECT_DOUBLE_EQ(running.processing.trajectory.ik.maxJointTorque_Nm, 40);
  EXPECT_EQ(running.processing.markers.tracker.maxFeatures, 12);
  EXPECT_DOUBLE_EQ(running.daemon.subject.mass_kg, 75);
  EXPECT_FALSE(running.processing.subject.mass_kg.has_value());  // no longer in the file
  EXPECT_DOUBLE_EQ(running.daemon.gpio.debounce_s, 0.03);
}

TEST(Config, GpioWiringKeys) {
  const DaemonConfig c = parseConfig(
      "[gpio]\nbutton_active_low = false\nled_active_low = true\ndebounce_s = 0.01\n",
      "armcapd.toml");
  EXPECT_FALSE(c.gpio.buttonActiveLow);
  EXPECT_TRUE(c.gpio.ledActiveLow);
  EXPECT_DOUBLE_EQ(c.gpio.debounce_s, 0.01);
  EXPECT_EQ(errorOf("[gpio]\ndebounce_s = 2\n"),
            "armcapd.toml:2: [gpio] debounce_s: expected a value in [0, 1], got 2");
}
