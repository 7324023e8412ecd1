// The armcap recording on disk (hal/recording.md, TUM RGB-D layout): reader and writer.
//
// A recording is a directory with rgb.txt, depth.txt, rgb/…png, depth/…png, camera.json and
// an optional subject.json. The functions here read and check it (every problem is one
// line naming the file, the line number where there is one, and what is wrong) and write it.
// They live in the hal_replay library; the replay camera (camera_replay.h), the recorder
// (camera_recorder.h) and the simulator command use them.
#pragma once

#include <armcap/hal/frame.h>
#include <armcap/hal/result.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace armcap::hal {

/// Who was recorded and which arm (subject.json). Every field is optional; command-line
/// flags override them and the pipeline estimates or defaults what is missing.
/// The file's own words, as plain data: hal does not include algo, so the daemon turns this
/// into the one algo::Subject (resolveSubject in process_pipeline.cpp).
struct SubjectInfo {
  std::optional<std::string> side;         ///< "left" or "right": the arm that moves
  std::optional<double> upperArmLength_m;  ///< shoulder marker to elbow marker (l1), metres
  std::optional<double> forearmLength_m;   ///< elbow marker to hand marker (l2), metres
  std::optional<double> height_m;          ///< body height, metres
  std::optional<double> mass_kg;           ///< body mass, kilograms
  std::optional<std::string> sex;          ///< "male" or "female" (anthropometric tables)
};

/// One frame line of rgb.txt or depth.txt.
struct IndexEntry {
  double timestamp_s = 0;  ///< the recording's own time base, seconds
  std::string path;        ///< relative to the recording directory, e.g. "rgb/1.033000.png"
  int line = 0;            ///< 1-based line number in its index file, for error messages
};

/// One line of gravity.txt: the accelerometer's reading at a colour frame.
struct GravityEntry {
  double timestamp_s = 0;               ///< the colour frame's timestamp
  std::array<double, 3> down_C{0, 1, 0};  ///< unit vector along gravity, camera frame (Frame::gravity_C)
  int line = 0;                         ///< 1-based line number in gravity.txt
};

/// A recording's index and metadata as found by openRecording(); no image is decoded.
struct RecordingContents {
  std::string directory;
  CameraInfo camera;                   ///< from camera.json (backend "replay")
  std::optional<SubjectInfo> subject;  ///< from subject.json when present
  std::vector<IndexEntry> color;       ///< rgb.txt, strictly increasing timestamps
  std::vector<IndexEntry> depth;       ///< depth.txt, strictly increasing timestamps
  std::vector<GravityEntry> gravity;   ///< gravity.txt when present (else empty)
};

/// Reads camera.json: width, height, fx, fy, cx, cy, depth_factor are required,
/// body_from_camera (a 3x3 rotation) and device optional. Unknown keys are ignored.
Result<CameraInfo> readCameraJson(const std::string& path);
/// Reads subject.json. A missing file is ErrorCode::NotFound.
Result<SubjectInfo> readSubjectJson(const std::string& path);
/// Reads one index file; displayName ("rgb.txt") prefixes every message. Comments (#) and
/// blank lines are skipped; every other line is "<timestamp_s> <relative path>".
Result<std::vector<IndexEntry>> readIndexFile(const std::string& path,
                                              const std::string& displayName);
/// Reads gravity.txt: "<timestamp_s> <gx> <gy> <gz>" per line, strictly increasing
/// timestamps, a vector of length 0.5-1.5 (normalised on reading). Comments and blank lines
/// as in readIndexFile.
Result<std::vector<GravityEntry>> readGravityFile(const std::string& path);
/// Reads and checks a whole recording directory: camera.json, rgb.txt (at least one
/// frame), depth.txt (may list none), subject.json if present, and that every listed file
/// exists. Image contents are checked when they are decoded (CameraReplay::read()).
Result<RecordingContents> openRecording(const std::string& directory);

/// Writes camera.json from a CameraInfo (intrinsics, depthFactor, bodyFromCamera, device).
Status writeCameraJson(const std::string& path, const CameraInfo& camera);
/// Writes subject.json with the fields that are set.
Status writeSubjectJson(const std::string& path, const SubjectInfo& subject);

/// A colour frame and the depth frame paired with it.
struct FramePair {
  std::size_t color = 0;             ///< index into the colour list
  std::optional<std::size_t> depth;  ///< index into the depth list; empty when unpaired
};

/// Pairs colour and depth timestamps as hal/recording.md says: each colour frame gets the depth
/// frame nearest in time if it is strictly closer than maxPairGap_s (associate.py's test;
/// ties: the earlier depth frame), else none. Unlike associate.py's greedy one-to-one
/// matching, a depth frame may serve two colour frames (the camera dropped the other
/// one's depth frame), and a colour frame never loses its nearest depth frame to a closer
/// colour frame. Returns one FramePair per colour frame, in colour order. Both inputs must
/// be increasing. O(N + M).
std::vector<FramePair> associateFrames(const std::vector<double>& color_s,
                                       const std::vector<double>& depth_s,
                                       double maxPairGap_s = 0.02);

/// How RecordingWriter encodes images.
struct RecordingWriterOptions {
  /// zlib level 0-9, or -1 for OpenCV's speed-tuned default (level 1 with only the SUB
  /// filter and run-length strategy): the fastest, which matters at 30 Hz; an explicit
  /// level makes libpng try every filter per row (see bench_replay for the numbers).
  int pngCompression = -1;
};

/// Writes a recording directory frame by frame. After every frame the index line is
/// flushed to the operating system, so a crash of the process loses at most the frame being
/// written (its PNG is written before its index line). Timestamps are written with 6
/// decimals (microseconds, as TUM does) and must increase after that rounding.
///
/// Threads: one thread at a time. Not copyable; movable.
class RecordingWriter {
 public:
  RecordingWriter();
  ~RecordingWriter();  ///< close()s
  RecordingWriter(RecordingWriter&&) noexcept;
  RecordingWriter& operator=(RecordingWriter&&) noexcept;

  /// Creates directory (and rgb/, depth/) and writes camera.json. Fails if the directory
  /// already holds a recording (rgb.txt, depth.txt or gravity.txt exists), so nothing is overwritten.
  Status open(const std::string& directory, const CameraInfo& camera,
              const RecordingWriterOptions& options = {});
  bool isOpen() const;
  /// Writes subject.json (any time while open).
  Status writeSubject(const SubjectInfo& subject);

  /// One colour image: width*height*3 bytes BGR, the size camera.json gives.
  Status writeColor(double timestamp_s, int width, int height, const uint8_t* bgr);
  /// One depth image: width*height values in depth units (0 = no measurement).
  Status writeDepth(double timestamp_s, int width, int height, const uint16_t* depth);
  /// One accelerometer reading (a unit vector along gravity in the camera frame) at a
  /// colour frame's timestamp: a line of gravity.txt, created at the first reading.
  Status writeGravity(double timestamp_s, const std::array<double, 3>& down_C);
  /// Both halves of a Frame at frame.deviceTime_s (depth only when frame.hasDepth()), and
  /// its accelerometer reading when it carries one (frame.gravity_C).
  Status write(const Frame& frame);

  std::size_t colorFramesWritten() const;
  std::size_t depthFramesWritten() const;
  const std::string& directory() const;

  /// Flushes and closes the index files. Idempotent.
  Status close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The timestamp as it appears in index files and file names ("1305031102.175304").
std::string formatTimestamp(double timestamp_s);

}  // namespace armcap::hal
