// The replay camera: a recording on disk (hal/recording.md) played back as a Camera.
#pragma once

#include <armcap/hal/camera.h>
#include <armcap/hal/recording.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace armcap::hal {

/// How a recording is played back.
struct ReplayOptions {
  std::string directory;       ///< the recording directory (rgb.txt, depth.txt, camera.json)
  bool realTime = false;       ///< true: read() waits so frames arrive at the pace of their
                               ///< timestamps (demos, the daemon); false: as fast as possible
  double maxPairGap_s = 0.02;  ///< colour/depth pairing window (associate.py default), seconds
  /// true: after the last frame, start again at the first instead of EndOfStream. Time goes
  /// on across the wrap: each pass's deviceTime_s is the recording's plus the passes before
  /// it, a pass lasting last - first colour timestamp plus one mean frame interval (1/30 s
  /// when that is not positive: one frame), so timestamps and Frame::number keep increasing (and in
  /// real time the first frame of a pass is due that one interval after the last).
  bool loop = false;
};

/// Plays a recording back through the Camera interface (house style: replay is just
/// another device). Each colour frame becomes one Frame, with the depth frame paired to it
/// by associateFrames() or with no depth; Frame::deviceTime_s is the colour timestamp of the
/// recording, Frame::hostMonotonic_s the host time of delivery.
///
/// Errors: open() checks what is cheap (camera.json, index files, existence of every listed
/// file) and returns a one-line Status naming the file and line. Images are decoded in
/// read(): a PNG that does not decode, has the wrong bit depth or channels, or a size other
/// than camera.json's, makes read() return ReadStatus::Error with lastError() naming the
/// file and its index line; the replay then stays at that frame (read() keeps returning
/// Error) until stop()/start() rewinds it.
///
/// Threads: one thread at a time.
class CameraReplay : public Camera {
 public:
  explicit CameraReplay(ReplayOptions options);
  ~CameraReplay() override;

  Status open() override;
  const CameraInfo& info() const override;
  /// Rewinds to the first frame and starts the clock of real-time playback.
  Status start() override;
  /// Real time: waits until the next frame is due (start() time + its offset in the
  /// recording); returns Timeout when that is more than timeout_ms away. A reader slower
  /// than real time gets the late frames at once: replay never drops frames, unlike a live
  /// camera. As fast as possible: never waits, ignores timeout_ms.
  ReadStatus read(Frame& frame, int timeout_ms) override;
  void stop() override;
  void close() override;
  Status lastError() const override;

  /// The recording as opened (index, subject.json). Only valid while Open or Streaming.
  const RecordingContents& recording() const { return contents_; }
  /// How many Frames a full playback delivers (= colour frames); 0 when Closed.
  std::size_t frameCount() const { return pairs_.size(); }
  /// How many colour frames have a depth partner within maxPairGap_s.
  std::size_t pairedFrameCount() const;
  /// Index of the next frame read() delivers (0 after start(), and after a loop's wrap).
  std::size_t position() const { return next_; }
  /// How many times a looping replay wrapped since start() (0 without loop).
  uint64_t passesCompleted() const { return passes_; }
  /// While Streaming: the next read() delivers the first colour frame at or after time_s
  /// (the recording's time base, the current pass's offset kept when looping; past the
  /// end: EndOfStream, or the next pass when looping). In real time the pace
  /// restarts from that frame, due at once. Clears a read() Error.
  Status seek(double time_s);

 private:
  enum class State { Closed, Open, Streaming };

  ReplayOptions options_;
  State state_ = State::Closed;
  RecordingContents contents_;
  std::vector<FramePair> pairs_;
  std::vector<std::optional<std::size_t>> gravityOf_;  // per colour frame: its gravity.txt line
  std::size_t next_ = 0;
  uint64_t delivered_ = 0;
  double hostStart_s_ = 0;      // host time at which frame paceOrigin_ is due (real time)
  std::size_t paceOrigin_ = 0;  // the frame real-time pacing counts from (0, or a seek)
  uint64_t passes_ = 0;         // loop: wraps since start()
  double passOffset_s_ = 0;     // loop: added to the recording's timestamps in this pass
  Status error_;

  void wrap();
};

}  // namespace armcap::hal
