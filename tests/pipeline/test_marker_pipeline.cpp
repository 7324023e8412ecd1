// MarkerPipeline on the simulated Kinect (every sensor flaw on) against its ground truth:
// how often each marker is located, 3D accuracy per depth-sampling method, body frame.
#include <armcap/daemon/camera_factory.h>
#include <armcap/daemon/marker_pipeline.h>
#include <armcap/hal/camera_sim.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

namespace armcap {
namespace {

using algo::Vec3;

double distance(const Vec3& a, const Vec3& b) {
  return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) +
                   (a.z - b.z) * (a.z - b.z));
}

struct MethodStats {
  std::array<double, 3> sum2{};
  std::array<int, 3> located{}, with3d{};
  std::vector<double> relativeError_m;  // |(elbow - shoulder) - truth|, body frame
  double rms(int i) const { return std::sqrt(sum2[i] / std::max(1, with3d[i])); }
};

TEST(MarkerPipelineSim, LocatesMarkersAndRobustPlaneDepthBeatsThePaperRule) {
  daemon::SimCameraSettings sim;
  sim.subject = 2;
  sim.trial = 1;
  sim.seed = 11;
  const std::shared_ptr<daemon::ProtocolScene> scene = daemon::makeProtocolScene(sim);
  hal::CameraSimSettings cameraSettings;
  cameraSettings.scene = scene;
  cameraSettings.seed = sim.seed;
  cameraSettings.duration_s = 8.0;  // rest, then the first reaches
  hal::CameraSim camera(cameraSettings);
  ASSERT_TRUE(camera.open().isOk());
  ASSERT_TRUE(camera.start().isOk());

  const algo::DepthSampling methods[3] = {algo::DepthSampling::RobustPlane,
                                          algo::DepthSampling::QuadMedian,
                                          algo::DepthSampling::PaperCentre3x3};
  std::vector<daemon::MarkerPipeline> pipelines;
  pipelines.reserve(3);
  for (algo::DepthSampling m : methods) {
    daemon::MarkerPipelineSettings settings;
    settings.depth.sampling = m;
    pipelines.emplace_back(camera.info(), settings);
  }
  ASSERT_TRUE(camera.info().bodyFromCamera.has_value());
  algo::Mat3 bodyFromCamera;
  std::copy(camera.info().bodyFromCamera->begin(), camera.info().bodyFromCamera->end(),
            bodyFromCamera.begin());

  std::array<MethodStats, 3> stats;
  int frames = 0;
  hal::Frame frame;
  while (camera.read(frame, 1000) == hal::ReadStatus::Frame) {
    const daemon::SimTruth truth = scene->truthAt(camera.lastSceneTime_s());
    const std::array<Vec3, 3> truthCamera = {truth.shoulder, truth.elbow, truth.hand};
    const auto truthBody = algo::toBodyRelativeToShoulder(bodyFromCamera, truthCamera);
    ++frames;
    for (int k = 0; k < 3; ++k) {
      const daemon::MarkerSample s = pipelines[k].process(frame);
      for (int i = 0; i < 3; ++i) {
        if (s.state[i] != algo::MarkerState::Lost) ++stats[k].located[i];
        if (algo::isMissing(s.camera_m[i])) continue;
        ++stats[k].with3d[i];
        stats[k].sum2[i] += std::pow(distance(s.camera_m[i], truthCamera[i]), 2);
      }
      if (!algo::isMissing(s.body_m[algo::kElbow]))
        stats[k].relativeError_m.push_back(
            distance(s.body_m[algo::kElbow], truthBody[algo::kElbow]));
    }
  }
  ASSERT_GT(frames, 200);
  for (int k = 0; k < 3; ++k) {
    std::printf("%-7s", algo::toString(methods[k]));
    for (int i = 0; i < 3; ++i)
      std::printf("  %s located %.3f with 3D %.3f RMS %.1f mm", algo::kMarkerNames[i],
                  double(stats[k].located[i]) / frames, double(stats[k].with3d[i]) / frames,
                  1e3 * stats[k].rms(i));
    std::printf("\n");
  }
  const MethodStats& plane = stats[0];
  const MethodStats& paper = stats[2];
  for (int i = 0; i < 3; ++i) {
    EXPECT_GE(double(plane.located[i]) / frames, 0.9) << algo::kMarkerNames[i];
    EXPECT_LT(plane.rms(i), 0.006) << algo::kMarkerNames[i];
  }
  // The robust plane over the quad beats the paper's centre pixel / 3x3 rule. Measured
  // (subject 2, trial 1, 8 s): plane 2.8 / 2.2 / 2.8 mm RMS (shoulder / elbow / hand),
  // median 3.7 / 3.3 / 3.8 mm, paper 4.0 / 4.0 / 4.8 mm.
  double planeSum = 0, paperSum = 0;
  for (int i = 0; i < 3; ++i) {
    planeSum += plane.rms(i);
    paperSum += paper.rms(i);
  }
  EXPECT_LT(planeSum, 0.8 * paperSum);
}

// Runs 2 s of subject 1 at rest and starting the first reach, camera tilted up 20 deg, at
// heightAboveShoulder_m (NaN: where the scene's installer puts it): the marker stage's hand
// counts, and how many frames the true hand marker is not wholly inside the image.
struct HandView {
  daemon::MarkerStageCounts hand;
  int frames = 0;
  int handOutside = 0;
};

HandView handViewAtTilt20(double heightAboveShoulder_m) {
  daemon::SimCameraSettings sim;
  sim.seed = 3;
  sim.mounting.tilt_deg = 20;
  sim.mounting.height_m = heightAboveShoulder_m;
  const std::shared_ptr<daemon::ProtocolScene> scene = daemon::makeProtocolScene(sim);
  hal::CameraSimSettings cameraSettings;
  cameraSettings.scene = scene;
  cameraSettings.seed = sim.seed;
  cameraSettings.duration_s = 2.0;
  hal::CameraSim camera(cameraSettings);
  HandView view;
  if (!camera.open().isOk() || !camera.start().isOk()) return view;
  daemon::MarkerPipeline pipeline(camera.info(), daemon::MarkerPipelineSettings{});
  const hal::Intrinsics& k = camera.info().intrinsics;
  hal::Frame frame;
  while (camera.read(frame, 1000) == hal::ReadStatus::Frame) {
    pipeline.process(frame);
    ++view.frames;
    const Vec3 hand = scene->truthAt(camera.lastSceneTime_s()).hand;
    const double u = k.fx * hand.x / hand.z + k.cx, v = k.fy * hand.y / hand.z + k.cy;
    const double half = 0.5 * 0.05 * k.fx / hand.z;  // half the 50 mm marker, px
    if (u < half || v < half || u > k.width - half || v > k.height - half) ++view.handOutside;
  }
  view.hand = pipeline.summary().markers[algo::kHand];
  return view;
}

TEST(MarkerPipelineSim, HandLeavingTheViewIsCountedOutOfView) {
  // At pelvis height (0.288 H below the shoulder, the paper's placement for a 15 deg tilt)
  // the resting hand is below the image's bottom edge; where the installer puts the camera
  // for 20 deg (about 0.15 m lower) the whole reach is in view.
  const double pelvis_m = -0.288 * algo::makeSubject(1, algo::Side::Right).height_m;
  const HandView low = handViewAtTilt20(pelvis_m);
  const HandView placed = handViewAtTilt20(algo::kNaN);
  std::printf("pelvis height: %d frames, hand outside %d, lost %zu, out of view %zu; installed: "
              "hand outside %d, lost %zu, out of view %zu\n",
              low.frames, low.handOutside, low.hand.lost, low.hand.outOfView, placed.handOutside,
              placed.hand.lost, placed.hand.outOfView);
  ASSERT_GT(low.frames, 40);
  EXPECT_GT(low.handOutside, low.frames / 3);
  // Every frame the hand is outside is lost, and counted out of view; a few more around
  // them (the marker partly cut by the edge) may be.
  EXPECT_GE(low.hand.outOfView, std::size_t(low.handOutside));
  EXPECT_LE(low.hand.outOfView, low.hand.lost);
  // Measured (seed 3): pelvis height 57 frames, the hand outside 42, lost and out of view 53;
  // installed: outside 0, lost 8 (hand lost in the image, away from its border), out of view 0.
  EXPECT_EQ(placed.handOutside, 0);
  EXPECT_EQ(placed.hand.outOfView, 0u);
  EXPECT_LT(placed.hand.lost, std::size_t(placed.frames / 4));
}

// The hand through the blob search (TrackerParams::blobSearch) on the protocol performed at
// 400 deg/s with a 25 ms exposure, the first 2 s (two fast reaches), and in the span of the
// second reach's smeared frames, with the hand in view or covered by the sleeve there.
struct BlobRun {
  int spanFrames = 0, spanLocated = 0, spanByBlob = 0;  // in the span
  int blobFrames = 0, blobTracked = 0, blobWith3d = 0;  // the whole clip
};

constexpr double kSmearedSpanStart_s = 1.645, kSmearedSpanEnd_s = 1.85;

BlobRun handThroughBlobSearch(bool covered) {
  daemon::SimCameraSettings sim;
  sim.subject = 1;
  sim.trial = 1;
  sim.seed = 101;
  sim.peakVelocity_degps = 400;
  sim.effects.exposure_s = 0.025;
  if (covered) sim.occlusions.push_back({algo::kHand, kSmearedSpanStart_s, kSmearedSpanEnd_s});
  const std::shared_ptr<daemon::ProtocolScene> scene = daemon::makeProtocolScene(sim);
  hal::CameraSimSettings cameraSettings;
  cameraSettings.scene = scene;
  cameraSettings.effects = sim.effects;
  cameraSettings.seed = sim.seed;
  cameraSettings.duration_s = 2.0;
  hal::CameraSim camera(cameraSettings);
  BlobRun run;
  if (!camera.open().isOk() || !camera.start().isOk()) return run;
  daemon::MarkerPipelineSettings settings;
  settings.tracker.blobSearch = true;
  daemon::MarkerPipeline pipeline(camera.info(), settings);
  const int i = algo::kHand;
  hal::Frame frame;
  while (camera.read(frame, 1000) == hal::ReadStatus::Frame) {
    const daemon::MarkerSample s = pipeline.process(frame);
    const double t = camera.lastSceneTime_s();
    if (t >= kSmearedSpanStart_s && t <= kSmearedSpanEnd_s) {
      ++run.spanFrames;
      run.spanLocated += s.state[i] != algo::MarkerState::Lost;
      run.spanByBlob += s.byBlob[i];
    }
    if (!s.byBlob[i]) continue;
    ++run.blobFrames;
    run.blobTracked += s.state[i] == algo::MarkerState::Tracked;
    run.blobWith3d += !algo::isMissing(s.camera_m[i]);
  }
  return run;
}

TEST(MarkerPipelineSim, BlobSearchFollowsASmearedHandAndACoveredOneAlike) {
  const BlobRun seen = handThroughBlobSearch(false);
  const BlobRun hidden = handThroughBlobSearch(true);
  std::printf("smeared span: %d frames; seen: located %d, by blob %d (blob frames %d, with 3D "
              "%d); covered: located %d, by blob %d\n",
              seen.spanFrames, seen.spanLocated, seen.spanByBlob, seen.blobFrames,
              seen.blobWith3d, hidden.spanLocated, hidden.spanByBlob);
  ASSERT_GE(seen.spanFrames, 5);
  // Seen, the smeared hand is followed by its blob there (measured: 5 of 6 frames)...
  EXPECT_GE(seen.spanByBlob, 3);
  // ...as Tracked, flagged, and without a 3D position (too coarse for the IK).
  EXPECT_EQ(seen.blobTracked, seen.blobFrames);
  EXPECT_EQ(seen.blobWith3d, 0);
  // Covered by the sleeve, the hand is "found" as well (measured: 5 of 6 frames, the same
  // positions): the limb's depth is unchanged, and a marker-sized patch of another colour
  // smeared over more than a marker side is what a smeared marker looks like. This is why
  // TrackerParams::blobSearch is off by default; a blob search that tells them apart makes
  // this expectation fail, and the default can then be reconsidered.
  EXPECT_EQ(hidden.spanFrames, seen.spanFrames);
  EXPECT_GE(hidden.spanByBlob, 3);
}

TEST(MarkerPipelineSim, WrongFrameSizeIsRejected) {
  hal::CameraInfo info;
  daemon::MarkerPipeline pipeline(info, daemon::MarkerPipelineSettings{});
  hal::Frame frame;
  frame.width = 320;
  frame.height = 240;
  frame.colorBgr.resize(320 * 240 * 3);
  EXPECT_THROW(pipeline.process(frame), std::invalid_argument);
  frame.width = 640;
  frame.height = 480;
  EXPECT_THROW(pipeline.process(frame), std::invalid_argument);  // buffer too short
  hal::CameraInfo bad;
  bad.intrinsics.fx = 0;
  EXPECT_THROW(daemon::MarkerPipeline(bad, daemon::MarkerPipelineSettings{}),
               std::invalid_argument);
}

}  // namespace
}  // namespace armcap
