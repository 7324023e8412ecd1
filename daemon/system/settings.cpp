// The configuration file's key table (settings.h) and the one engine, on toml++, that reads
// it, prints the effective settings and the key list, and applies the live keys on SIGHUP.
#include <armcap/daemon/settings.h>

#include <armcap/algo/depth_lifting.h>
#include <armcap/daemon/camera_backends.h>

#include "toml_table_reader.h"

#include <arpa/inet.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <functional>
#include <optional>
#include <set>
#include <sstream>
#include <type_traits>
#include <variant>

namespace armcap::daemon {

namespace {

using Interval = std::array<double, 2>;  ///< a [min, max] key's value
using Value = std::variant<std::string, double, long long, bool, Interval>;

enum class Kind { Text, Choice, Number, Integer, Boolean, MinMax };
enum class Apply { Live, Restart };
constexpr Apply kLive = Apply::Live;
constexpr Apply kRestart = Apply::Restart;

/// A value that a key's own rule refuses (thrown by its setter or validator; the engine adds
/// file, line, table and key).
class BadValue : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One key: its description, how its TOML value is checked, and where it lives in Settings.
struct Key {
  const char* table;
  const char* name;
  Kind kind;
  const char* unit;
  double min;  ///< Number, Integer; Interval: both ends
  double max;
  bool aboveMin;  ///< min itself is refused: (min, max]
  std::vector<std::string> choices;
  Apply apply;
  const char* meaning;
  std::function<Value(const Settings&)> get = {};
  std::function<void(Settings&, const Value&)> set = {};  ///< throws BadValue
  /// SIGHUP's copy of a live key; empty = set(get(fresh)).
  std::function<void(Settings&, const Settings&)> copy = {};
};

// `field` is a generic lambda returning a reference into Settings (const or not): the key's
// home. int fields hold Integer values, which travel as long long.
template <class Field>
Key bound(Key key, Field field) {
  key.get = [field](const Settings& s) -> Value {
    const auto& v = field(s);
    if constexpr (std::is_same_v<std::decay_t<decltype(v)>, int>)
      return static_cast<long long>(v);
    else
      return v;
  };
  key.set = [field](Settings& s, const Value& v) {
    auto& out = field(s);
    using T = std::decay_t<decltype(out)>;
    if constexpr (std::is_same_v<T, int>)
      out = static_cast<int>(std::get<long long>(v));
    else
      out = std::get<T>(v);
  };
  return key;
}

#define ARMCAP_FIELD(path) [](auto& s) -> auto& { return s.path; }

template <class Field>
Key number(const char* table, const char* name, const char* unit, double min, double max,
           Apply apply, const char* meaning, Field field) {
  return bound(Key{table, name, Kind::Number, unit, min, max, false, {}, apply, meaning}, field);
}

/// (0, max]: a positive number.
template <class Field>
Key positive(const char* table, const char* name, const char* unit, double max, Apply apply,
             const char* meaning, Field field) {
  return bound(Key{table, name, Kind::Number, unit, 0, max, true, {}, apply, meaning}, field);
}

template <class Field>
Key integer(const char* table, const char* name, const char* unit, double min, double max,
            Apply apply, const char* meaning, Field field) {
  return bound(Key{table, name, Kind::Integer, unit, min, max, false, {}, apply, meaning}, field);
}

template <class Field>
Key boolean(const char* table, const char* name, Apply apply, const char* meaning, Field field) {
  return bound(Key{table, name, Kind::Boolean, "", 0, 0, false, {}, apply, meaning}, field);
}

/// A string; validate returns "" or what is wrong with it.
template <class Field>
Key text(const char* table, const char* name, Apply apply, const char* meaning, Field field,
         std::string (*validate)(const std::string&) = nullptr) {
  Key key = bound(Key{table, name, Kind::Text, "", 0, 0, false, {}, apply, meaning}, field);
  if (validate) {
    key.set = [set = key.set, validate](Settings& s, const Value& v) {
      const std::string problem = validate(std::get<std::string>(v));
      if (!problem.empty()) throw BadValue(problem);
      set(s, v);
    };
  }
  return key;
}

template <class Field>
Key choice(const char* table, const char* name, std::vector<std::string> choices, Apply apply,
           const char* meaning, Field field) {
  return bound(
      Key{table, name, Kind::Choice, "", 0, 0, false, std::move(choices), apply, meaning}, field);
}

// --- rules of single keys ------------------------------------------------------------------

// A TOML basic string: --check-config's output must parse back to the same value, also for
// a path or device with a backslash or quote (fuzz_config).
std::string tomlString(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (u < 0x20 || u == 0x7f) {
      char escape[8];
      std::snprintf(escape, sizeof escape, "\\u%04X", u);
      out += escape;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// A host name of valid DNS syntax (RFC 1123): dot-separated labels of 1-63 letters, digits
// and hyphens, not starting or ending with a hyphen, at most 253 characters, the last label
// not all digits (so that a mistyped IPv4 address such as "10.0.0.300" is not a name).
bool isHostName(const std::string& host) {
  if (host.empty() || host.size() > 253) return false;
  size_t start = 0;
  bool lastAllDigits = false;
  while (start <= host.size()) {
    size_t end = host.find('.', start);
    if (end == std::string::npos) end = host.size();
    const std::string label = host.substr(start, end - start);
    if (label.empty() || label.size() > 63 || label.front() == '-' || label.back() == '-')
      return false;
    for (const char ch : label)
      if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '-') return false;
    lastAllDigits = label.find_first_not_of("0123456789") == std::string::npos;
    start = end + 1;
  }
  return !lastAllDigits;
}

// [api] listen, from the text alone (no lookup, no bind: those are the API's start, which
// retries): "" when fine, else what is wrong. ADDRESS is an IPv4 literal, a bracketed IPv6
// literal, or a host name ("localhost" is one) resolved when the API starts.
std::string checkListen(const std::string& listen) {
  const std::string expected = "expected \"ADDRESS:PORT\", got " + quoted(listen);
  // The port follows the last colon, or for a bracketed IPv6 address the "]:" after it.
  const bool bracketed = !listen.empty() && listen.front() == '[';
  const size_t close = bracketed ? listen.find("]:") : std::string::npos;
  const size_t colon =
      bracketed ? (close == std::string::npos ? close : close + 1) : listen.rfind(':');
  if (colon == std::string::npos) return expected;
  const std::string host = listen.substr(0, colon);
  const std::string port = listen.substr(colon + 1);
  if (port.empty() || port.size() > 5 ||
      port.find_first_not_of("0123456789") != std::string::npos || std::stol(port) > 65535)
    return "port " + quoted(port) + " is not a number in 0-65535 (0 picks a free port)";
  if (host.empty()) return expected;
  unsigned char address[16];
  if (bracketed) {
    if (inet_pton(AF_INET6, host.substr(1, host.size() - 2).c_str(), address) == 1) return "";
    return "address " + quoted(host) + " is not a bracketed IPv6 address such as \"[::1]\"";
  }
  if (host.find(':') != std::string::npos)
    return "address " + quoted(host) + ": an IPv6 address goes in brackets, as in \"[::1]:8080\"";
  if (inet_pton(AF_INET, host.c_str(), address) == 1 || isHostName(host)) return "";
  return "address " + quoted(host) +
         " is not an IPv4 address, a bracketed IPv6 address or a host name";
}

std::string notEmpty(const std::string& value) { return value.empty() ? "must not be empty" : ""; }

std::vector<std::string> cameraBackendNames() {
  std::vector<std::string> names;
  for (const CameraBackendInfo& b : kCameraBackends) names.emplace_back(b.name);
  return names;
}

// [subject]: a key of armcapd's session defaults (SubjectConfig, always set) that is also,
// when the file gives it, the subject under a recording's subject.json (SubjectOverrides).
Key subjectNumber(const char* name, const char* unit, double min, double max, const char* meaning,
                  double SubjectConfig::*daemonField,
                  std::optional<double> SubjectOverrides::*processingField) {
  Key key{"subject", name, Kind::Number, unit, min, max, false, {}, kLive, meaning};
  key.get = [daemonField](const Settings& s) -> Value { return s.daemon.subject.*daemonField; };
  key.set = [daemonField, processingField](Settings& s, const Value& v) {
    s.daemon.subject.*daemonField = std::get<double>(v);
    s.processing.subject.*processingField = std::get<double>(v);
  };
  key.copy = [daemonField, processingField](Settings& to, const Settings& from) {
    to.daemon.subject.*daemonField = from.daemon.subject.*daemonField;
    to.processing.subject.*processingField = from.processing.subject.*processingField;
  };
  return key;
}

// [subject] side and sex: a name in SubjectConfig, the parsed value in SubjectOverrides.
template <class T>
Key subjectChoice(const char* name, std::vector<std::string> choices, const char* meaning,
                  std::string SubjectConfig::*daemonField,
                  std::optional<T> SubjectOverrides::*processingField, T (*parse)(const std::string&)) {
  Key key{"subject", name, Kind::Choice, "", 0, 0, false, std::move(choices), kLive, meaning};
  key.get = [daemonField](const Settings& s) -> Value { return s.daemon.subject.*daemonField; };
  key.set = [daemonField, processingField, parse](Settings& s, const Value& v) {
    s.daemon.subject.*daemonField = std::get<std::string>(v);
    s.processing.subject.*processingField = parse(std::get<std::string>(v));
  };
  key.copy = [daemonField, processingField](Settings& to, const Settings& from) {
    to.daemon.subject.*daemonField = from.daemon.subject.*daemonField;
    to.processing.subject.*processingField = from.processing.subject.*processingField;
  };
  return key;
}

algo::Side sideFrom(const std::string& name) {
  return algo::parseSide(name).value_or(algo::Side::Right);  // a choice: checked before
}
algo::Sex sexFrom(const std::string& name) {
  return name == "female" ? algo::Sex::Female : algo::Sex::Male;
}

// [ik] joint ranges: [min, max] in degrees of joint j, stored in radians.
Key jointRange(const char* name, int joint, const char* meaning) {
  Key key{"ik", name, Kind::MinMax, "deg", -360, 360, false, {}, kLive, meaning};
  key.get = [joint](const Settings& s) -> Value {
    const algo::IkSettings& ik = s.processing.trajectory.ik;
    return Interval{algo::rad2deg(ik.minAngle_rad[joint]), algo::rad2deg(ik.maxAngle_rad[joint])};
  };
  key.set = [joint](Settings& s, const Value& v) {
    algo::IkSettings& ik = s.processing.trajectory.ik;
    ik.minAngle_rad[joint] = algo::deg2rad(std::get<Interval>(v)[0]);
    ik.maxAngle_rad[joint] = algo::deg2rad(std::get<Interval>(v)[1]);
  };
  return key;
}

// --- the table -----------------------------------------------------------------------------

const std::vector<Key>& keyTable() {
  static const std::vector<Key> keys = [] {
    std::vector<Key> k;
    // [camera]: the capture source; opened at start-up.
    k.push_back(choice("camera", "backend", cameraBackendNames(), kRestart,
                       "which RGB-D source feeds the live capture", ARMCAP_FIELD(daemon.camera.backend)));
    k.push_back(text("camera", "device", kRestart,
                     "\"\" = the first device; openni2: a device URI; freenect: an index \"0\", \"1\", ...",
                     ARMCAP_FIELD(daemon.camera.device)));
    k.push_back(text("camera", "path", kRestart, "replay: the recording directory (hal/recording.md)",
                     ARMCAP_FIELD(daemon.camera.path)));
    k.push_back(boolean("camera", "realtime", kRestart, "replay: deliver frames at the recorded pace",
                        ARMCAP_FIELD(daemon.camera.realtime)));
    k.push_back(boolean("camera", "loop", kRestart,
                        "replay: start again at the end, time and frame numbers running on",
                        ARMCAP_FIELD(daemon.camera.loop)));
    k.push_back(integer("camera", "seed", "", 0, static_cast<double>(1LL << 62), kRestart,
                        "sim: the simulated motion and sensor noise follow from it",
                        ARMCAP_FIELD(daemon.camera.seed)));
    k.push_back(choice("camera", "side", {"right", "left"}, kRestart,
                       "sim: the arm the simulated subject moves", ARMCAP_FIELD(daemon.camera.side)));
    k.push_back(integer("camera", "subject", "", 1, 1000000, kRestart,
                        "sim: reproducible anthropometry (as `armcap simulate --subject`)",
                        ARMCAP_FIELD(daemon.camera.subject)));
    k.push_back(text("camera", "control", kRestart,
                     "sim: a fault-injection FIFO (hal/camera_sim.h); \"\" = none",
                     ARMCAP_FIELD(daemon.camera.control)));
    k.push_back(number("camera", "tilt_deg", "deg", -27, 27, kRestart,
                       "sim: camera tilt above horizontal (as `armcap simulate --tilt`)",
                       ARMCAP_FIELD(daemon.camera.tiltDeg)));
    k.push_back(number("camera", "turn_deg", "deg", -30, 30, kRestart,
                       "sim: camera turn about the vertical, > 0 towards the front",
                       ARMCAP_FIELD(daemon.camera.turnDeg)));
    k.push_back(number("camera", "roll_deg", "deg", -15, 15, kRestart,
                       "sim: camera roll about its optical axis", ARMCAP_FIELD(daemon.camera.rollDeg)));
    k.push_back(boolean("camera", "hide_mounting", kRestart,
                        "sim: report no body_from_camera, as a live camera",
                        ARMCAP_FIELD(daemon.camera.hideMounting)));
    k.push_back(number("camera", "sheet_yaw_deg", "deg", -30, 30, kRestart,
                       "sim: the calibration sheet's placement error about the vertical",
                       ARMCAP_FIELD(daemon.camera.sheetYawDeg)));
    k.push_back(number("camera", "sheet_lean_deg", "deg", -15, 15, kRestart,
                       "sim: the calibration sheet's lean", ARMCAP_FIELD(daemon.camera.sheetLeanDeg)));
    k.push_back(number("camera", "reconnect_interval_s", "s", 0.1, 3600, kRestart,
                       "while the camera is missing, try to open it this often",
                       ARMCAP_FIELD(daemon.camera.reconnectInterval_s)));
    k.push_back(number("camera", "stall_timeout_s", "s", 0.2, 600, kRestart,
                       "no usable frame for this long while streaming = camera lost",
                       ARMCAP_FIELD(daemon.camera.stallTimeout_s)));

    // [gpio]: the start/stop button and the four LEDs (hal::GpioConfig); opened at start-up.
    k.push_back(choice("gpio", "backend", {"gpiod", "sim", "none"}, kRestart,
                       "the button and LEDs: libgpiod lines, a simulation, or none",
                       ARMCAP_FIELD(daemon.gpio.backend)));
    k.push_back(text("gpio", "chip", kRestart, "gpiod: chip name, /dev path or label",
                     ARMCAP_FIELD(daemon.gpio.chip)));
    k.push_back(integer("gpio", "button_line", "", 0, 4095, kRestart,
                        "gpiod: the start/stop button's line offset on the chip",
                        ARMCAP_FIELD(daemon.gpio.buttonLine)));
    k.push_back(integer("gpio", "led_ready_line", "", 0, 4095, kRestart, "gpiod: the ready LED's line",
                        ARMCAP_FIELD(daemon.gpio.ledReadyLine)));
    k.push_back(integer("gpio", "led_recording_line", "", 0, 4095, kRestart,
                        "gpiod: the recording LED's line", ARMCAP_FIELD(daemon.gpio.ledRecordingLine)));
    k.push_back(integer("gpio", "led_processing_line", "", 0, 4095, kRestart,
                        "gpiod: the processing LED's line", ARMCAP_FIELD(daemon.gpio.ledProcessingLine)));
    k.push_back(integer("gpio", "led_fault_line", "", 0, 4095, kRestart, "gpiod: the fault LED's line",
                        ARMCAP_FIELD(daemon.gpio.ledFaultLine)));
    k.push_back(boolean("gpio", "button_active_low", kRestart,
                        "gpiod: a press pulls the button line low (pull-up wiring); false: high",
                        ARMCAP_FIELD(daemon.gpio.buttonActiveLow)));
    k.push_back(boolean("gpio", "led_active_low", kRestart,
                        "gpiod: an LED is lit by driving its line low (sinking wiring)",
                        ARMCAP_FIELD(daemon.gpio.ledActiveLow)));
    k.push_back(number("gpio", "debounce_s", "s", 0, 1, kRestart,
                       "button edges closer than this to the last accepted one are bounce",
                       ARMCAP_FIELD(daemon.gpio.debounce_s)));
    k.push_back(text("gpio", "control", kRestart,
                     "sim: a FIFO the daemon creates; the line \"press\" presses the button once, "
                     "\"hold S\" holds it S seconds",
                     ARMCAP_FIELD(daemon.gpio.control)));
    k.push_back(number("gpio", "long_press_s", "s", 0.5, 30, kRestart,
                       "a press held this long while idle starts a calibration (fires while held)",
                       ARMCAP_FIELD(daemon.gpio.longPress_s)));

    // [calibration]: measuring the mounting, and "camera moved".
    k.push_back(number("calibration", "capture_s", "s", 0.5, 60, kLive,
                       "frames of the calibration sheet are captured for this long (up to 3 times as long "
                       "while fewer than 10 frames showed the sheet: a slow camera)",
                       ARMCAP_FIELD(daemon.calibration.capture_s)));
    k.push_back(number("calibration", "check_interval_s", "s", 1, 86400, kLive,
                       "\"camera moved\": idle or recording, the camera is checked this often",
                       ARMCAP_FIELD(daemon.calibration.checkInterval_s)));
    k.push_back(integer("calibration", "check_frames", "", 1, 60, kLive,
                        "... on this many consecutive frames against the still scene",
                        ARMCAP_FIELD(daemon.calibration.checkFrames)));
    k.push_back(number("calibration", "moved_threshold_deg", "deg", 0.5, 20, kLive,
                       "a rotation above this in two checks in a row: camera moved",
                       ARMCAP_FIELD(daemon.calibration.movedThreshold_deg)));

    // [storage]
    k.push_back(text("storage", "state_dir", kRestart,
                     "the SQLite database (armcap.db), the API token, recordings/",
                     ARMCAP_FIELD(daemon.storage.stateDir), notEmpty));
    k.push_back(number("storage", "batch_interval_s", "s", 0.01, 1, kLive,
                       "captured samples are committed at least this often",
                       ARMCAP_FIELD(daemon.storage.batchInterval_s)));
    k.push_back(integer("storage", "batch_max_samples", "", 1, 100000, kLive,
                        "... or as soon as this many are waiting",
                        ARMCAP_FIELD(daemon.storage.batchMaxSamples)));
    k.push_back(number("storage", "retention_days", "d", 0, 36500, kRestart,
                       "a done session's samples and files go once it is older and the hub holds "
                       "them (POST /api/v1/sessions/acknowledge); 0 = never",
                       ARMCAP_FIELD(daemon.storage.retentionDays)));

    // [api]: the REST API's socket and limits, set up at start-up.
    k.push_back(text("api", "listen", kRestart,
                     "\"ADDRESS:PORT\" (IPv4, [IPv6] or a host name); port 0 picks a free port",
                     ARMCAP_FIELD(daemon.api.listen), checkListen));
    k.push_back(text("api", "token_file", kRestart, "\"\" = STATE_DIR/api.token, created 0600",
                     ARMCAP_FIELD(daemon.api.tokenFile)));
    k.push_back(choice("api", "tls", {"files", "self-signed"}, kRestart,
                       "files: HTTPS with tls_cert and tls_key (neither: HTTP); self-signed: "
                       "HTTPS with STATE_DIR/tls-key.pem and tls-cert.pem, made at first start",
                       ARMCAP_FIELD(daemon.api.tls)));
    k.push_back(text("api", "tls_cert", kRestart, "with tls_key: HTTPS (both or neither)",
                     ARMCAP_FIELD(daemon.api.tlsCert)));
    k.push_back(text("api", "tls_key", kRestart, "the TLS certificate's private key",
                     ARMCAP_FIELD(daemon.api.tlsKey)));
    k.push_back(integer("api", "max_connections", "", 1, 10000, kRestart,
                        "open connections at once; one more gets 503",
                        ARMCAP_FIELD(daemon.api.maxConnections)));
    k.push_back(integer("api", "max_connections_per_address", "", 1, 10000, kRestart,
                        "the same, per client address (<= max_connections)",
                        ARMCAP_FIELD(daemon.api.maxConnectionsPerAddress)));
    k.push_back(number("api", "request_timeout_s", "s", 0.5, 3600, kRestart,
                       "a request must arrive whole within this",
                       ARMCAP_FIELD(daemon.api.requestTimeout_s)));
    k.push_back(number("api", "idle_timeout_s", "s", 1, 3600, kRestart,
                       "a connection silent this long is closed", ARMCAP_FIELD(daemon.api.idleTimeout_s)));

    // [jobs]: the nightly IK queue.
    {
      Key schedule{"jobs", "schedule", Kind::Text, "", 0, 0, false, {}, kLive,
                   "the IK jobs' window, local time \"HH:MM-HH:MM\" (may wrap midnight), or \"immediate\""};
      schedule.get = [](const Settings& s) -> Value { return s.daemon.jobs.schedule; };
      schedule.set = [](Settings& s, const Value& v) {
        try {
          s.daemon.jobs.window = parseScheduleWindow(std::get<std::string>(v));
        } catch (const ConfigError& e) {
          throw BadValue(e.what());
        }
        s.daemon.jobs.schedule = std::get<std::string>(v);
      };
      k.push_back(schedule);
    }
    k.push_back(integer("jobs", "max_tries", "", 1, 100, kLive,
                        "a job failing or interrupted this often is marked failed",
                        ARMCAP_FIELD(daemon.jobs.maxTries)));
    k.push_back(number("jobs", "max_job_duration_s", "s", 1, 7 * 86400.0, kLive,
                       "a job running longer stops feeding the systemd watchdog",
                       ARMCAP_FIELD(daemon.jobs.maxJobDuration_s)));

    // [session]
    k.push_back(number("session", "max_duration_s", "s", 1, 86400, kLive,
                       "a recording session stops by itself after this long",
                       ARMCAP_FIELD(daemon.session.maxDuration_s)));
    k.push_back(boolean("session", "keep_recording", kRestart,
                        "also keep the RGB-D images for re-processing (privacy: off)",
                        ARMCAP_FIELD(daemon.session.keepRecording)));
    k.push_back(text("session", "recording_dir", kRestart,
                     "\"\" = STATE_DIR/recordings (one folder per session)",
                     ARMCAP_FIELD(daemon.session.recordingDir)));

    // [subject]: a session's defaults; for `armcap process` under the recording's subject.json.
    k.push_back(subjectChoice<algo::Side>("side", {"right", "left"}, "the arm measured",
                                          &SubjectConfig::side, &SubjectOverrides::side, sideFrom));
    k.push_back(subjectNumber("upper_arm_length_m", "m", 0, 1,
                              "l1, shoulder to elbow marker; 0 = estimate from the data",
                              &SubjectConfig::upperArmLength_m, &SubjectOverrides::upperArm_m));
    k.push_back(subjectNumber("forearm_length_m", "m", 0, 1,
                              "l2, elbow to hand marker; 0 = estimate from the data",
                              &SubjectConfig::forearmLength_m, &SubjectOverrides::forearm_m));
    k.push_back(subjectNumber("height_m", "m", 0.5, 2.5, "for the anthropometric tables (torque limit)",
                              &SubjectConfig::height_m, &SubjectOverrides::height_m));
    k.push_back(subjectNumber("mass_kg", "kg", 10, 300, "for the anthropometric tables (torque limit)",
                              &SubjectConfig::mass_kg, &SubjectOverrides::mass_kg));
    k.push_back(subjectChoice<algo::Sex>("sex", {"male", "female"},
                                         "for the anthropometric tables", &SubjectConfig::sex,
                                         &SubjectOverrides::sex, sexFrom));

    // [pipeline]: the offline signal chain (TrajectorySettings).
    k.push_back(number("pipeline", "resample_rate_hz", "Hz", 1, 1000, kLive,
                       "uniform rate after resampling (paper: 30 Hz)",
                       ARMCAP_FIELD(processing.trajectory.signal.resample.rate_Hz)));
    {
      // Seconds in the file, samples of the resampled rate in GapFillParams: declared after
      // resample_rate_hz, which the engine has then set.
      Key maxGap{"pipeline", "max_gap_s", Kind::Number, "s", 0.001, 10, false, {}, kLive,
                 "gaps shorter than this are spline-filled, longer stay empty (paper: < 5 samples)"};
      maxGap.get = [](const Settings& s) -> Value {
        const algo::SignalChainParams& p = s.processing.trajectory.signal;
        return p.gapFill.maxGap_samples / p.resample.rate_Hz;
      };
      maxGap.set = [](Settings& s, const Value& v) {
        algo::SignalChainParams& p = s.processing.trajectory.signal;
        p.gapFill.maxGap_samples =
            std::max(1, static_cast<int>(std::lround(std::get<double>(v) * p.resample.rate_Hz)));
      };
      k.push_back(maxGap);
    }
    k.push_back(number("pipeline", "filter_cutoff_hz", "Hz", 0.1, 500, kLive,
                       "zero-phase Butterworth low-pass cut-off (< resample_rate_hz / 2)",
                       ARMCAP_FIELD(processing.trajectory.signal.lowPass.cutoff_Hz)));
    k.push_back(integer("pipeline", "filter_order", "", 1, 8, kLive,
                        "its order per pass (run forward and backward)",
                        ARMCAP_FIELD(processing.trajectory.signal.lowPass.order)));
    k.push_back(integer("pipeline", "ik_window_samples", "", 1, 1000, kLive,
                        "IK: free samples per windowed SLSQP refinement",
                        ARMCAP_FIELD(processing.trajectory.ik.refinementWindowSamples)));

    // [ik]: the constraints of the IK (paper II.C; algo::IkSettings).
    k.push_back(jointRange("flexion_range_deg", 0, "(2a) theta1, arm raised forward"));
    k.push_back(jointRange("abduction_range_deg", 1, "(2a) theta2, arm raised sideways"));
    k.push_back(jointRange("rotation_range_deg", 2, "(2a) theta3, internal rotation"));
    k.push_back(jointRange("elbow_range_deg", 3, "(2a) theta4, 0 = straight"));
    {
      Key velocity{"ik", "max_velocity_deg_s", Kind::Number, "deg/s", 0, 10000, true, {}, kLive,
                   "(2c) joint velocity limit (paper: 90)"};
      velocity.get = [](const Settings& s) -> Value {
        return algo::rad2deg(s.processing.trajectory.ik.maxJointVelocity_radps);
      };
      velocity.set = [](Settings& s, const Value& v) {
        s.processing.trajectory.ik.maxJointVelocity_radps = algo::deg2rad(std::get<double>(v));
      };
      k.push_back(velocity);
    }
    k.push_back(boolean("ik", "raise_velocity_limit", kLive,
                        "raise (2c) to what the markers show when they move faster",
                        ARMCAP_FIELD(processing.trajectory.ik.raiseVelocityLimitWhenExceeded)));
    k.push_back(positive("ik", "max_torque_nm", "N.m", 10000, kLive,
                         "(2b) joint torque limit (paper: 100)",
                         ARMCAP_FIELD(processing.trajectory.ik.maxJointTorque_Nm)));
    k.push_back(boolean("ik", "enforce_torque_limit", kLive, "false = (2b) only reported",
                        ARMCAP_FIELD(processing.trajectory.ik.enforceTorqueLimit)));

    // [markers], [tracker], [depth]: the marker stage (algo::TrackerParams, DepthLiftParams).
    k.push_back(text("markers", "dictionary", kLive,
                     "an OpenCV ArUco dictionary name (\"DICT_4X4_50\", ...) or \"custom\"",
                     ARMCAP_FIELD(processing.markers.tracker.markers.dictionary.name)));
    k.push_back(integer("markers", "shoulder_id", "", 0, 9999, kLive, "the shoulder marker's id (Mk3)",
                        ARMCAP_FIELD(processing.markers.tracker.markers.shoulderId)));
    k.push_back(integer("markers", "elbow_id", "", 0, 9999, kLive, "the elbow marker's id (Mk1)",
                        ARMCAP_FIELD(processing.markers.tracker.markers.elbowId)));
    k.push_back(integer("markers", "hand_id", "", 0, 9999, kLive, "the hand marker's id (Mk2)",
                        ARMCAP_FIELD(processing.markers.tracker.markers.handId)));
    k.push_back(positive("markers", "size_m", "m", 1, kLive, "printed side of the black square",
                         ARMCAP_FIELD(processing.markers.tracker.markers.markerSize_m)));
    k.push_back(integer("tracker", "reanchor_every_frames", "", 1, 100000, kLive,
                        "KLT tracks are re-anchored on a detection this often",
                        ARMCAP_FIELD(processing.markers.tracker.reanchorEvery_frames)));
    k.push_back(integer("tracker", "roi_upsample", "", 1, 8, kLive,
                        "region resize factor before detection (helps small markers)",
                        ARMCAP_FIELD(processing.markers.tracker.roiUpsample)));
    k.push_back(positive("tracker", "roi_margin_sides", "", 20, kLive,
                         "search region margin around a marker, in marker sides",
                         ARMCAP_FIELD(processing.markers.tracker.roiMargin_sides)));
    k.push_back(integer("tracker", "full_frame_search_every_frames", "", 1, 100000, kLive,
                        "a lost marker is searched in the whole frame this often",
                        ARMCAP_FIELD(processing.markers.tracker.fullFrameSearchEvery_frames)));
    k.push_back(integer("tracker", "max_features", "", 3, 10000, kLive, "KLT features seeded per marker",
                        ARMCAP_FIELD(processing.markers.tracker.maxFeatures)));
    k.push_back(integer("tracker", "min_tracked_points", "", 1, 10000, kLive,
                        "fewer tracked features than this: the marker is lost",
                        ARMCAP_FIELD(processing.markers.tracker.minTrackedPoints)));
    k.push_back(positive("tracker", "forward_backward_max_px", "px", 100, kLive,
                         "forward-backward check: largest round-trip error",
                         ARMCAP_FIELD(processing.markers.tracker.forwardBackwardMax_px)));
    {
      Key sampling{"depth", "sampling", Kind::Choice, "", 0, 0, false, {"plane", "median", "paper"},
                   kLive, "a marker centre's depth: robust plane, quad median, or the paper's 3x3"};
      sampling.get = [](const Settings& s) -> Value {
        return std::string(algo::toString(s.processing.markers.depth.sampling));
      };
      sampling.set = [](Settings& s, const Value& v) {
        s.processing.markers.depth.sampling =
            algo::depthSamplingFromString(std::get<std::string>(v).c_str());
      };
      k.push_back(sampling);
    }
    k.push_back(positive("depth", "quad_scale", "", 1.5, kLive,
                         "marker quad shrink about its centre before sampling (1 = whole quad)",
                         ARMCAP_FIELD(processing.markers.depth.quadScale)));
    k.push_back(positive("depth", "outlier_threshold_m", "m", 1, kLive,
                         "a depth sample farther than this from the fit is an outlier",
                         ARMCAP_FIELD(processing.markers.depth.outlierThreshold_m)));

    // [log]
    k.push_back(choice("log", "level", {"error", "warning", "info", "debug"}, kLive,
                       "journald priority; messages above it are dropped",
                       ARMCAP_FIELD(daemon.log.level)));
    return k;
  }();
  return keys;
}

#undef ARMCAP_FIELD

/// Rules over several keys of one table, checked once the table is read; reject(key, what)
/// throws naming the key (its line when the file gives it).
using Reject = std::function<void(const char* key, const std::string& what)>;
struct TableCheck {
  const char* table;
  void (*check)(const Settings&, const Reject&);
};

const TableCheck kTableChecks[] = {
    {"camera",
     [](const Settings& s, const Reject& reject) {
       const CameraConfig& c = s.daemon.camera;
       if (c.backend == "replay" && c.path.empty())
         reject("path", "backend \"replay\" needs path = \"DIR\" (a recording)");
       // libfreenect numbers its Kinects 0, 1, ... (armcap cameras lists them); URIs are
       // OpenNI2's.
       if (c.backend == "freenect" && !c.device.empty() &&
           (c.device.size() > 3 || c.device.find_first_not_of("0123456789") != std::string::npos))
         reject("device",
                "backend \"freenect\" takes a device index \"0\" .. \"999\" (or \"\" = the "
                "first), got " +
                    quoted(c.device));
     }},
    {"gpio",
     [](const Settings& s, const Reject& reject) {
       if (s.daemon.gpio.backend == "sim" && s.daemon.gpio.control.empty())
         reject("control", "backend \"sim\" needs control = \"PATH\" (a FIFO)");
     }},
    {"api",
     [](const Settings& s, const Reject& reject) {
       const ApiConfig& a = s.daemon.api;
       if (a.maxConnectionsPerAddress > a.maxConnections)
         reject("max_connections_per_address", "must not exceed max_connections");
       if (a.tlsCert.empty() != a.tlsKey.empty())
         reject(a.tlsCert.empty() ? "tls_cert" : "tls_key",
                "tls_cert and tls_key must be set together");
       if (a.tls == "self-signed" && !a.tlsCert.empty())
         reject("tls", "\"self-signed\" makes its own key and certificate in STATE_DIR: leave "
                       "tls_cert and tls_key empty (or use tls = \"files\" with them)");
     }},
    {"pipeline",
     [](const Settings& s, const Reject& reject) {
       const algo::SignalChainParams& p = s.processing.trajectory.signal;
       if (p.lowPass.cutoff_Hz >= p.resample.rate_Hz / 2)
         reject("filter_cutoff_hz", "must be below half of resample_rate_hz (Nyquist)");
     }},
};

// --- the engine ----------------------------------------------------------------------------

std::vector<std::string> tableNames() {
  std::vector<std::string> names;
  for (const Key& key : keyTable())
    if (std::find(names.begin(), names.end(), key.table) == names.end())
      names.emplace_back(key.table);
  return names;
}

std::string formatNumber(double v) {
  char text[64];
  std::snprintf(text, sizeof text, "%.10g", v);
  std::string s = text;
  if (s.find_first_of(".eEin") == std::string::npos) s += ".0";
  return s;
}

std::string formatValue(const Value& value) {
  return std::visit(
      [](const auto& v) -> std::string {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, std::string>)
          return tomlString(v);
        else if constexpr (std::is_same_v<T, double>)
          return formatNumber(v);
        else if constexpr (std::is_same_v<T, long long>)
          return std::to_string(v);
        else if constexpr (std::is_same_v<T, bool>)
          return v ? "true" : "false";
        else
          return "[" + formatNumber(v[0]) + ", " + formatNumber(v[1]) + "]";
      },
      value);
}

std::string shortNumber(double v) {
  char text[64];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

// "[-30, 30]", "(0, 1]", or the choices.
std::string rangeOf(const Key& key) {
  switch (key.kind) {
    case Kind::Number:
    case Kind::Integer:
    case Kind::MinMax:
      return (key.aboveMin ? "(" : "[") + shortNumber(key.min) + ", " + shortNumber(key.max) + "]";
    case Kind::Choice: {
      std::string out;
      for (const std::string& c : key.choices) out += (out.empty() ? "" : " | ") + quoted(c);
      return out;
    }
    default:
      return "";
  }
}

const char* typeName(Kind kind) {
  switch (kind) {
    case Kind::Text: return "string";
    case Kind::Choice: return "choice";
    case Kind::Number: return "number";
    case Kind::Integer: return "integer";
    case Kind::Boolean: return "boolean";
    case Kind::MinMax: return "[min, max]";
  }
  return "";
}

class Reader {
 public:
  Reader(const toml::table& root, std::string file) : root_(root), file_(std::move(file)) {}

  void read(Settings& s) const {
    const std::vector<std::string> tables = tableNames();
    for (const auto& [name, node] : root_) {
      const std::string table(name.str());
      if (std::find(tables.begin(), tables.end(), table) == tables.end())
        throw ConfigError(where(node) + "[" + table + "]: unknown table");
      if (!node.is_table())
        throw ConfigError(where(node) + table + ": expected a table [" + table + "]");
    }
    for (const std::string& table : tables) readTable(table, s);
  }

 private:
  void readTable(const std::string& table, Settings& s) const {
    const toml::table* values = root_[table].as_table();
    std::set<std::string> known;
    for (const Key& key : keyTable()) {
      if (key.table != table) continue;
      known.insert(key.name);
      const toml::node* node = values ? values->get(key.name) : nullptr;
      if (!node) continue;
      const Value value = convert(key, *node);
      try {
        key.set(s, value);
      } catch (const BadValue& e) {
        fail(table, key.name, node, e.what());
      } catch (const std::invalid_argument& e) {
        fail(table, key.name, node, e.what());
      }
    }
    if (values) {
      for (const auto& [name, node] : *values) {
        const std::string key(name.str());
        if (!known.count(key)) fail(table, key, &node, "unknown key");
      }
    }
    for (const TableCheck& check : kTableChecks) {
      if (check.table != table) continue;
      check.check(s, [&](const char* key, const std::string& what) {
        fail(table, key, values ? values->get(key) : nullptr, what);
      });
    }
  }

  Value convert(const Key& key, const toml::node& node) const {
    auto bad = [&](const std::string& what) { fail(key.table, key.name, &node, what); };
    switch (key.kind) {
      case Kind::Text:
      case Kind::Choice: {
        if (!node.is_string()) bad("expected a string, got " + describeTomlValue(node));
        const std::string value = *node.value<std::string>();
        if (key.kind == Kind::Choice &&
            std::find(key.choices.begin(), key.choices.end(), value) == key.choices.end())
          bad("expected " + rangeOf(key) + ", got " + quoted(value));
        return value;
      }
      case Kind::Number: {
        if (!node.is_number()) bad("expected a number, got " + describeTomlValue(node));
        const double value = *node.value<double>();
        if (!inRange(key, value)) bad(rangeProblem(key, shortNumber(value)));
        return value;
      }
      case Kind::Integer: {
        // Integer nodes only: a float (1e300) is refused before any conversion, and the
        // range is checked on the 64-bit value before an int key narrows it.
        if (!node.is_integer()) bad("expected an integer, got " + describeTomlValue(node));
        const long long value = *node.value<long long>();
        if (value < key.min || value > key.max)
          bad(rangeProblem(key, std::to_string(value)));
        return value;
      }
      case Kind::Boolean:
        if (!node.is_boolean()) bad("expected true or false, got " + describeTomlValue(node));
        return *node.value<bool>();
      case Kind::MinMax: {
        const toml::array* a = node.as_array();
        if (!a || a->size() != 2 || !(*a)[0].is_number() || !(*a)[1].is_number())
          bad(std::string("expected [min, max] in ") + key.unit + ", got " +
              describeTomlValue(node));
        const Interval value{*(*a)[0].value<double>(), *(*a)[1].value<double>()};
        if (!(value[0] < value[1]) || !inRange(key, value[0]) || !inRange(key, value[1]))
          bad("expected min < max, both in " + rangeOf(key) + ", got [" +
              shortNumber(value[0]) + ", " + shortNumber(value[1]) + "]");
        return value;
      }
    }
    return {};
  }

  static bool inRange(const Key& key, double v) {
    return std::isfinite(v) && (key.aboveMin ? v > key.min : v >= key.min) && v <= key.max;
  }

  static std::string rangeProblem(const Key& key, const std::string& got) {
    return "expected a value in " + rangeOf(key) + ", got " + got;
  }

  // "FILE:LINE: " at node, or "FILE: " for a key the file lacks.
  std::string where(const toml::node* node) const {
    if (node && node->source().begin.line > 0)
      return file_ + ":" + std::to_string(node->source().begin.line) + ": ";
    return file_ + ": ";
  }
  std::string where(const toml::node& node) const { return where(&node); }

  [[noreturn]] void fail(const std::string& table, const std::string& key, const toml::node* node,
                         const std::string& what) const {
    throw ConfigError(where(node) + "[" + table + "] " + key + ": " + what);
  }

  const toml::table& root_;
  std::string file_;
};

}  // namespace

std::vector<SettingKey> settingKeys() {
  const Settings defaults;
  std::vector<SettingKey> out;
  for (const Key& key : keyTable())
    out.push_back({key.table, key.name, typeName(key.kind), key.unit, rangeOf(key),
                   formatValue(key.get(defaults)), key.apply == kLive, key.meaning});
  return out;
}

std::string formatSettingKeys() {
  auto cell = [](std::string text) {
    for (size_t at = text.find('|'); at != std::string::npos; at = text.find('|', at + 2))
      text.replace(at, 1, "\\|");
    return text;
  };
  std::ostringstream o;
  o << "| key | type | unit | range | default | SIGHUP | meaning |\n|---|---|---|---|---|---|---|\n";
  for (const SettingKey& k : settingKeys())
    o << "| `[" << k.table << "] " << k.name << "` | " << k.type << " | " << k.unit << " | "
      << cell(k.range) << " | `" << cell(k.defaultValue) << "` | " << (k.live ? "live" : "restart")
      << " | " << cell(k.meaning) << " |\n";
  return o.str();
}

Settings parseSettings(const std::string& text, const std::string& fileName) {
  Settings settings;
  Reader(parseToml(text, fileName), fileName).read(settings);
  return settings;
}

Settings loadSettings(const std::string& path) {
  return parseSettings(readConfigFile(path), path);
}

DaemonConfig parseConfig(const std::string& text, const std::string& fileName) {
  return parseSettings(text, fileName).daemon;
}

DaemonConfig loadConfig(const std::string& path) { return loadSettings(path).daemon; }

std::string formatSettings(const Settings& settings) {
  std::ostringstream o;
  bool first = true;
  for (const std::string& table : tableNames()) {
    o << (first ? "" : "\n") << "[" << table << "]\n";
    first = false;
    for (const Key& key : keyTable())
      if (key.table == table) o << key.name << " = " << formatValue(key.get(settings)) << "\n";
  }
  return o.str();
}

std::string applyLiveSettings(Settings& running, const Settings& fresh) {
  std::string needRestart;
  std::set<std::string> reported;
  auto report = [&](const std::string& name) {
    if (reported.insert(name).second) needRestart += (needRestart.empty() ? "" : ", ") + name;
  };
  for (const std::string& table : tableNames()) {
    bool wholeTableRestarts = true;
    for (const Key& key : keyTable())
      if (key.table == table && key.apply == kLive) wholeTableRestarts = false;
    for (const Key& key : keyTable()) {
      if (key.table != table) continue;
      if (key.apply == kLive) {
        if (key.copy)
          key.copy(running, fresh);
        else
          key.set(running, key.get(fresh));
      } else if (key.get(running) != key.get(fresh)) {
        report(wholeTableRestarts ? "[" + table + "]" : table + "." + key.name);
      }
    }
  }
  return needRestart;
}

void loadProcessConfig(const std::string& path, ProcessSettings& settings) {
  Settings s;
  s.processing = settings;
  try {
    Reader(parseToml(readConfigFile(path), path), path).read(s);
  } catch (const ConfigError& e) {
    throw ProcessError(e.what());
  }
  settings = s.processing;
}

}  // namespace armcap::daemon
