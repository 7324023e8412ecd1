// Camera frames -> marker tracker -> 3D marker samples in the body frame (paper II.B, Fig. 2).
//
// The thin adapter between hal (frames) and algo (tracker, depth lifting): it wraps each
// hal::Frame in algo views without copying, tracks the three markers, lifts their centres
// with the registered depth, rotates them into the body frame B of algo/kinematics.md and
// subtracts the shoulder marker (the IK's input, paper II.C). It also counts what happened,
// for the "tracking" section of report.json.
#pragma once

#include <armcap/algo/depth_lifting.h>
#include <armcap/algo/tracker.h>
#include <armcap/algo/types.h>
#include <armcap/daemon/mounting.h>
#include <armcap/hal/frame.h>

#include <array>
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace armcap::daemon {

/// Settings of the detection-tracking and depth stage (TOML [markers], [tracker], [depth]).
struct MarkerPipelineSettings {
  algo::TrackerParams tracker;  ///< dictionary, ids, marker size, detector, KLT, re-detection
  algo::DepthLiftParams depth;  ///< how a marker centre's depth is read
  /// Which arm moves: picks the default mounting when camera.json has no body_from_camera.
  algo::Side side = algo::Side::Right;
  /// A measured mounting, used when camera.json has no body_from_camera (chooseMounting).
  std::optional<Mounting> mounting;
  std::string mountingSource;  ///< names it in the report: "mounting file PATH"
  /// Gravity measured before the stage (armcap process: the recording's first seconds),
  /// used by chooseMounting() when there is neither camera.json's nor a measured mounting.
  std::optional<GravityMeasurement> gravity;
};

/// The three markers at one colour frame.
struct MarkerSample {
  double time_s = 0;  ///< the frame's device timestamp (the recording's own time base)
  /// Indexed by algo::MarkerIndex (0 shoulder Mk3, 1 elbow Mk1, 2 hand Mk2).
  std::array<algo::MarkerState, 3> state{algo::MarkerState::Lost, algo::MarkerState::Lost,
                                         algo::MarkerState::Lost};
  /// Tracked by the marker's blob (its pattern smeared): an image position of lower quality,
  /// the quad's orientation and size carried over (algo::MarkerObservation::byBlob); it is
  /// not lifted (camera_m stays missing).
  std::array<bool, 3> byBlob{};
  std::array<algo::Pixel, 3> centre_px{};  ///< image centre, valid unless Lost
  std::array<algo::Vec3, 3> camera_m{algo::kMissingVec3, algo::kMissingVec3,
                                     algo::kMissingVec3};  ///< camera frame C, metres
  /// Rotated into the axes of the body frame B (p = R_BC p_C), origin still at the camera:
  /// what the trajectory stage takes (the IK subtracts the shoulder after gap filling, so a
  /// shoulder dropout does not remove the elbow and hand samples), metres.
  std::array<algo::Vec3, 3> bodyAxes_m{algo::kMissingVec3, algo::kMissingVec3, algo::kMissingVec3};
  /// Body frame B proper: relative to the shoulder marker (so [0] is 0 when present),
  /// metres; missing when the marker or the shoulder has no 3D position.
  std::array<algo::Vec3, 3> body_m{algo::kMissingVec3, algo::kMissingVec3, algo::kMissingVec3};
};

/// Per marker: what happened over the frames (fractions = count / frames).
struct MarkerStageCounts {
  std::size_t detected = 0;
  std::size_t tracked = 0;
  std::size_t byBlob = 0;  ///< of tracked: by the depth blob (the pattern smeared)
  std::size_t lost = 0;
  std::size_t noDepth = 0;    ///< located in the image but no usable depth: missing in 3D
  std::size_t missing3d = 0;  ///< no 3D position (lost or no depth)
  /// Of lost: in a run of lost frames next to which (before or after) the marker was seen
  /// within one marker side of the image's border: it left the camera's view (or was lost at
  /// its edge), which a camera placed to see the whole reach avoids.
  std::size_t outOfView = 0;
};

/// What the stage did, for report.json.
struct MarkerStageSummary {
  std::size_t frames = 0;
  std::size_t framesWithDepth = 0;     ///< with usable depth
  std::size_t framesGarbageDepth = 0;  ///< with depth that checkFrame() called noise
  double firstTime_s = 0;
  double lastTime_s = 0;
  double medianInterval_s = 0;  ///< of the frame timestamps
  double maxInterval_s = 0;
  std::array<MarkerStageCounts, 3> markers;
  std::size_t fullFrameDetections = 0;
  std::size_t roiDetections = 0;
  std::size_t kltMarkerFrames = 0;
  std::size_t blobSearches = 0;  ///< depth-blob matches tried (fast markers not found otherwise)
  double trackingTime_s = 0;         ///< host time spent in detection-tracking
  double liftingTime_s = 0;          ///< host time spent in depth lifting and the body frame
  /// The rotation p_B = R_BC p_C used, what it is and where it came from (chooseMounting).
  MountingChoice mounting;

  /// Frames per second of the input over its time span (0 with fewer than two frames).
  double measuredRate_Hz() const;
};

/// What makes a frame unusable before any tracking.
enum class FrameFault {
  None,          ///< usable
  WrongSize,     ///< width x height differ from the camera's intrinsics, or a buffer's size
                 ///< differs from width x height (colour 3 bytes a pixel, depth 1 unit a pixel)
  GarbageDepth,  ///< the depth image is noise (see checkFrame): it gives no 3D position
};
const char* frameFaultName(FrameFault fault);

/// The verdict on one frame; detail says what is wrong ("" when usable).
struct FrameCheck {
  FrameFault fault = FrameFault::None;
  std::string detail;
  /// Of the grid's measured depth pixels, the fraction out of range or jumping (0..1; 0
  /// when the frame has no depth, its size is wrong or too few pixels are measured).
  double depthNoiseFraction = 0;
  bool usable() const { return fault == FrameFault::None; }
};

/// Checks a frame against the intrinsics of the camera that sent it: sizes first, then,
/// when it has depth, whether that depth is noise. Noise means: on a grid of every 4th pixel
/// of every 4th row, at least 100 pixels measured (non-zero) and more than half of them
/// either outside depth's [minDepth_m, maxDepth_m] or more than 10 % away from the pixel to
/// their right. A real depth image (smooth surfaces, jumps only along outlines) stays far
/// below half (the Kinect v1 and PrimeSense frames of tests/data: 0.1-2 %, an Azure Kinect
/// frame 16 %, the simulator 0.1 %); random or saturated (0xFFFF) depth is above 85 %.
/// Costs about 40 us at 640x480 (median on simulator frames, test_sim_spoiled_frames).
/// Thread-safe (pure).
FrameCheck checkFrame(const hal::Frame& frame, const hal::Intrinsics& intrinsics,
                      const algo::DepthLiftParams& depth = {});

/// Turns frames into MarkerSamples. Feed frames in time order. Not thread-safe.
class MarkerPipeline {
 public:
  /// Throws std::invalid_argument for impossible settings (see MarkerTracker) or a camera
  /// whose intrinsics are not positive.
  MarkerPipeline(const hal::CameraInfo& camera, const MarkerPipelineSettings& settings);
  ~MarkerPipeline();
  MarkerPipeline(MarkerPipeline&&) noexcept;
  MarkerPipeline& operator=(MarkerPipeline&&) noexcept;

  /// One frame. Throws std::invalid_argument when checkFrame() finds its size wrong (callers
  /// that must not throw check first). Depth that checkFrame() calls noise is not lifted:
  /// the markers keep their image positions and have no 3D position (counted in
  /// MarkerStageSummary::framesGarbageDepth), instead of a position metres away.
  MarkerSample process(const hal::Frame& frame);

  const MarkerStageSummary& summary() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace armcap::daemon
