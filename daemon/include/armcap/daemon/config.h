// armcapd's own tables of the configuration file (daemon/daemon.md) as plain structs; the key
// table that fills them (and the processing tables) is settings.h's.
#pragma once

#include <stdexcept>
#include <string>

namespace armcap::daemon {

/// A configuration file that cannot be used: what() is one line naming the file and the key,
/// e.g. `armcapd.toml:12: [jobs] schedule: expected "HH:MM-HH:MM" or "immediate", got "1am"`.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// [camera]: which RGB-D source feeds the live capture.
struct CameraConfig {
  std::string backend = "openni2";  ///< a name of kCameraBackends (camera_backends.h)
  /// "" = the first device; openni2: a device URI; freenect: an index "0", "1", ... (a
  /// non-number is a config error: libfreenect has no URIs).
  std::string device;
  std::string path;      ///< replay: the recording directory (hal/recording.md)
  bool realtime = true;  ///< replay: deliver at the recorded pace
  /// replay (a recording directory; an .oni file plays once): start again at the end, with
  /// timestamps and frame numbers running on (hal::ReplayOptions::loop).
  bool loop = false;
  long long seed = 1;                ///< sim: the simulated motion and noise are fixed by it
  std::string side = "right";        ///< sim: which arm the simulated subject moves
  int subject = 1;                   ///< sim: reproducible anthropometry (armcap simulate)
  std::string control;               ///< sim: fault-injection FIFO (hal/camera_sim.h); "" = none
  double tiltDeg = 15;        ///< sim: camera tilt above horizontal (SimMounting)
  double turnDeg = 0;         ///< sim: camera turn about the vertical, > 0 towards the front
  double rollDeg = 0;         ///< sim: camera roll about its optical axis
  bool hideMounting = false;  ///< sim: the camera reports no body_from_camera (as a live one)
  double sheetYawDeg = 0;     ///< sim: the calibration scene's sheet placement error
  double sheetLeanDeg = 0;
  double reconnectInterval_s = 3.0;  ///< retry open() this often while the camera is missing
  double stallTimeout_s = 2.0;       ///< no usable frame this long while streaming = camera lost
};

/// [gpio]: the start/stop button and the four LEDs.
struct GpioConfig {
  std::string backend = "gpiod";   ///< "gpiod" | "sim" | "none"
  std::string chip = "gpiochip0";  ///< gpiod: chip name or path
  int buttonLine = 17;             ///< gpiod: line offsets on the chip
  int ledReadyLine = 22;
  int ledRecordingLine = 23;
  int ledProcessingLine = 24;
  int ledFaultLine = 25;
  std::string control;  ///< sim: FIFO the daemon creates; the line "press" presses the button
  bool buttonActiveLow = true;  ///< hal::GpioConfig::buttonActiveLow (pull-up wiring)
  bool ledActiveLow = false;    ///< hal::GpioConfig::ledActiveLow (sinking wiring)
  double debounce_s = 0.03;     ///< hal::GpioConfig::debounce_s
  /// A press held this long starts a calibration (fired while still held); shorter ones
  /// start or stop a session.
  double longPress_s = 3.0;
};

/// [calibration]: measuring the camera's mounting from the calibration sheet.
struct CalibrationConfig {
  double capture_s = 3.0;  ///< frames of the sheet are captured for this long
  /// "Camera moved": between sessions the camera is checked against the still scene kept
  /// at the last good calibration this often (seconds), on check_frames consecutive frames;
  /// a rotation above moved_threshold_deg, seen by two checks in a row, is a moved camera.
  double checkInterval_s = 300;
  int checkFrames = 6;
  double movedThreshold_deg = 2.0;
};

/// [storage]: where the database lives and how capture batches reach it.
struct StorageConfig {
  std::string stateDir = "/var/lib/armcap";  ///< armcap.db, api.token, recordings/
  double batchInterval_s = 0.5;              ///< commit queued samples at least this often (<= 1)
  int batchMaxSamples = 64;                  ///< ... or as soon as this many are queued
  /// A done session's samples and files are removed once it is older than this many days
  /// (fractions allowed) and the clinic hub has confirmed it holds them; 0 = never.
  double retentionDays = 0;
};

/// [api]: the REST API. Checked at load from the text alone: listen's form, tls_cert and
/// tls_key set together, and neither with tls = "self-signed". Whether the address binds, a name resolves, and the TLS and token
/// files can be read are conditions of the API's start (it retries), not config errors.
struct ApiConfig {
  /// "ADDRESS:PORT", PORT 0-65535 (0 picks a free port). ADDRESS: an IPv4 literal
  /// ("0.0.0.0" = every interface), a bracketed IPv6 literal ("[::1]", "[::]"), or a host
  /// name of RFC 1123 syntax ("localhost", "box.local"; labels of letters, digits and
  /// hyphens, the last not all digits), resolved when the API starts.
  std::string listen = "127.0.0.1:8080";
  std::string tokenFile;  ///< "" = STATE_DIR/api.token
  /// "files": HTTPS with tlsCert and tlsKey when both are set, HTTP when neither is;
  /// "self-signed": HTTPS with the key and certificate armcapd makes in STATE_DIR at its
  /// first start (tls_certificate.h; tlsCert and tlsKey stay empty).
  std::string tls = "files";
  std::string tlsCert;    ///< both set: HTTPS; both empty: HTTP
  std::string tlsKey;
  int maxConnections = 128;           ///< open at once; one more gets 503
  int maxConnectionsPerAddress = 32;  ///< open at once from one client address
  double requestTimeout_s = 10;       ///< a request must arrive whole within this
  double idleTimeout_s = 5;           ///< a connection silent this long is closed
};

/// A daily window of local wall-clock time, minutes after midnight; may wrap midnight.
struct ScheduleWindow {
  bool immediate = false;  ///< "immediate": any time the box is idle
  int start_min = 60;      ///< inclusive
  int end_min = 300;       ///< exclusive; end < start wraps past midnight

  /// True when minuteOfDay (0..1439, local time) lies inside the window.
  bool contains(int minuteOfDay) const;
};

/// Parses "HH:MM-HH:MM" or "immediate"; throws ConfigError(message without file/key prefix).
ScheduleWindow parseScheduleWindow(const std::string& text);

/// [jobs]: the nightly constrained-IK queue.
struct JobsConfig {
  std::string schedule = "01:00-05:00";  ///< nightly window, local time; or "immediate"
  ScheduleWindow window;                 ///< schedule, parsed
  int maxTries = 3;                      ///< a job failing (or interrupted) this often is failed
  double maxJobDuration_s = 3600;        ///< watchdog: a job running longer counts as stuck
};

/// [session]: what one recording session may do.
struct SessionConfig {
  double maxDuration_s = 900;  ///< a session stops by itself after this long
  bool keepRecording = false;  ///< also keep the RGB-D images (privacy: off by default)
  std::string recordingDir;    ///< "" = STATE_DIR/recordings; one folder per session
};

/// [subject]: defaults for a session's subject (subject.json keys of hal/recording.md).
struct SubjectConfig {
  std::string side = "right";   ///< "right" | "left"
  double upperArmLength_m = 0;  ///< l1, shoulder to elbow marker; 0 = estimate from data
  double forearmLength_m = 0;   ///< l2, elbow to hand marker; 0 = estimate from data
  double height_m = 1.75;       ///< anthropometric tables (torque constraint)
  double mass_kg = 75;
  std::string sex = "male";  ///< "male" | "female"
};

/// [log]: journald priorities; messages above the level are dropped.
struct LogConfig {
  std::string level = "info";  ///< "error" | "warning" | "info" | "debug"
};

/// armcapd's tables. Defaults are the values documented in config/armcapd.toml.
struct DaemonConfig {
  CameraConfig camera;
  GpioConfig gpio;
  CalibrationConfig calibration;
  StorageConfig storage;
  ApiConfig api;
  JobsConfig jobs;
  SessionConfig session;
  SubjectConfig subject;
  LogConfig log;

  /// STATE_DIR/armcap.db
  std::string databasePath() const;
  /// session.recordingDir or STATE_DIR/recordings
  std::string recordingsPath() const;
};

}  // namespace armcap::daemon
