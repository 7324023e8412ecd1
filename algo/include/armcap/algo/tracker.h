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
  Tracked,   ///< carried from the previous frame: by KLT (>= minTrackedPoints survived) or,
             ///< for a fast marker whose pattern the exposure smeared, by its depth blob
             ///< (MarkerObservation::byBlob)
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
  /// The ROI follows the marker's image velocity; it grows by this many frames' worth of
  /// that motion (a fast movement accelerates and brakes between frames).
  double roiSpeedMargin_frames = 0.5;

  // Fast markers: when the exposure smears the pattern past decoding, the depth image (not
  // smeared the same way) still shows the limb, and the smear is the pattern averaged along
  // the motion. Around where the velocity puts the marker, the depth patch of where it was
  // last located and its last detected pattern smeared along the motion are matched
  // (normalised cross-correlation). Off by default: on the simulator's fast protocol
  // (bench_fast_tracking) it locates more frames, but at 400 deg/s most of the extra
  // positions are more than half a marker side off (the marker turns and grows between
  // the last sharp frame and the smeared ones, and the hand passes in front of the thigh
  // at nearly its depth), and the angles got worse. Nor does it tell a covered marker from a
  // smeared one: the hand under the sleeve in a fast reach is "found" in the same frames at
  // the same places (test_marker_pipeline's BlobSearchFollowsASmearedHandAndACoveredOneAlike),
  // since the limb's depth stays and a marker-sized patch smeared over more than a marker
  // side looks like the smeared marker.
  bool blobSearch = false;
  /// Only markers moving at least this many marker sides a frame: a slow marker that is not
  /// found is hidden or turned away, not smeared, and its blob is not it.
  double blobMinSpeed_sides = 0.25;
  int blobMaxFrames = 15;        ///< consecutive blob frames before the marker counts as lost
  double blobMinScore = 0.45;    ///< mean correlation the match needs (-1..1)
  double blobPatch_sides = 1.4;  ///< half the depth patch's side, in marker sides
  double blobDepthSpan_m = 0.3;  ///< depth kept around the marker (nearer/farther clipped)
  /// Weight of the depth patch's correlation in the blob's score, the smeared pattern's
  /// getting the rest (0..1).
  double blobDepthWeight = 0.5;
};

/// One marker in one frame.
struct MarkerObservation {
  MarkerState state = MarkerState::Lost;
  MarkerQuad corners{};   ///< valid unless Lost
  Pixel centre{};         ///< quadCentre(corners); valid unless Lost
  int trackedPoints = 0;  ///< KLT features that survived (Tracked), else seeded features
  /// Tracked by its depth blob, not by its pattern: the quad is the last one moved to where
  /// the blob is (orientation and size not measured); blobScore is the match's correlation.
  bool byBlob = false;
  double blobScore = 0;
};

/// What the tracker did on one frame (for the report and the benchmark).
struct TrackerFrameStats {
  int fullFrameDetections = 0;  ///< 0 or 1
  int roiDetections = 0;        ///< ROI detector runs
  int kltMarkers = 0;           ///< markers propagated by KLT
  int blobMarkers = 0;          ///< markers located by their depth blob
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
  /// whose size differs from the previous frames. depth, when given, is the frame's depth
  /// registered to the colour image (same size, else it is ignored): it lets fast, smeared
  /// markers be followed by their blob (TrackerParams::blobSearch).
  TrackerOutput process(const ImageView& image, const DepthView* depth = nullptr);
  /// Forgets all markers (next frame starts with a whole-frame detection).
  void reset();

  const TrackerParams& params() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace armcap::algo
