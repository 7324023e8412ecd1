// Detection-tracking of the three markers over a video (paper II.B, Fig. 2): ArUco + KLT.
#pragma once

#include <armcap/algo/image.h>
#include <armcap/algo/markers.h>

#include <array>
#include <cstdint>
#include <memory>

namespace armcap::algo {

/// How a marker was obtained in one frame.
enum class MarkerState : uint8_t {
  Detected,  ///< found by the ArUco detector (ROI or whole frame) in this frame
  Tracked,   ///< carried from the previous frame by KLT (>= minTrackedPoints survived)
  Lost,      ///< neither: a missing sample (gap filling / the occlusion IK deal with it)
};

const char* toString(MarkerState state);

/// Tracker settings. Defaults measured with tests/bench/bench_tracker.cpp.
struct TrackerParams {
  MarkerSet markers;
  DetectorParams detector;

  // KLT (paper: "A Kanade-Lucas-Tomasi feature-tracking algorithm tracked the detected
  // markers"; features come from goodFeaturesToTrack inside the marker quad instead of SURF).
  int maxFeatures = 30;                ///< features seeded per marker
  double featureQuality = 0.01;        ///< goodFeaturesToTrack qualityLevel (of the best)
  double featureMinDistance_px = 2;    ///< between seeded features
  int kltWindow_px = 9;                ///< LK search window side (odd)
  int kltPyramidLevels = 2;            ///< pyramid levels above the full resolution
  double forwardBackwardMax_px = 0.7;  ///< forward-backward check: max round-trip error
  /// Paper: "a marker is considered lost if the number of corresponding tracked points is
  /// inferior to three".
  int minTrackedPoints = 3;

  // Re-detection.
  /// Re-anchor a tracked marker with an ROI detection every this many frames (KLT drifts);
  /// 1 = try the ROI detector every frame, KLT only bridges the frames where it fails.
  int reanchorEvery_frames = 1;
  /// ROI around the marker's last quad: its bounding box grown by this many marker sides.
  double roiMargin_sides = 1.0;
  int roiUpsample = 2;  ///< ROI resize factor before detection (helps ~17 px markers)
  /// A lost marker is searched in the whole frame at most every this many frames (the ROI
  /// around its last position is tried every frame for roiSearchFrames frames first).
  int fullFrameSearchEvery_frames = 2;
  int roiSearchFrames = 10;  ///< frames a lost marker is looked for near its last position
};

/// One marker in one frame.
struct MarkerObservation {
  MarkerState state = MarkerState::Lost;
  MarkerQuad corners{};   ///< valid unless Lost
  Pixel centre{};         ///< quadCentre(corners); valid unless Lost
  int trackedPoints = 0;  ///< KLT features that survived (Tracked), else seeded features
};

/// What the tracker did on one frame (for the report and the benchmark).
struct TrackerFrameStats {
  int fullFrameDetections = 0;  ///< 0 or 1
  int roiDetections = 0;        ///< ROI detector runs
  int kltMarkers = 0;           ///< markers propagated by KLT
};

struct TrackerOutput {
  std::array<MarkerObservation, kMarkerCount> markers;  ///< indexed by MarkerIndex
  TrackerFrameStats stats;
};

/// Follows the three markers through consecutive frames of one video. Keeps the previous
/// frame's pyramid; feed frames in order. Not thread-safe.
class MarkerTracker {
 public:
  /// Throws std::invalid_argument for impossible parameters (unknown dictionary, repeated
  /// ids, non-positive sizes).
  explicit MarkerTracker(const TrackerParams& params = {});
  ~MarkerTracker();
  MarkerTracker(MarkerTracker&&) noexcept;
  MarkerTracker& operator=(MarkerTracker&&) noexcept;

  /// Processes the next frame. Throws std::invalid_argument for an empty image or one
  /// whose size differs from the previous frames.
  TrackerOutput process(const ImageView& image);
  /// Forgets all markers (next frame starts with a whole-frame detection).
  void reset();

  const TrackerParams& params() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace armcap::algo
