// Tracker on synthetic video with known corners: rates, accuracy, occlusion, bad input.
#include "synthetic_scene.h"

#include <armcap/algo/tracker.h>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

namespace armcap {
namespace {

using algo::MarkerState;

algo::ImageView viewOf(const cv::Mat& bgr) {
  return {bgr.cols, bgr.rows, static_cast<int>(bgr.step), bgr.data};
}

struct RunStats {
  std::array<int, 3> detected{}, tracked{}, lost{};
  std::vector<double> centreError_px;  // for frames where the marker was located
  int frames = 0;
  int fullFrameDetections = 0;
};

// Runs the tracker on `frames` synthetic frames; occludedElbow = [first, last) hidden frames.
RunStats runVideo(const algo::TrackerParams& params, const test::SceneParams& scene, int frames,
                  double maxSpeed_px, double maxTilt_rad, int occludedFrom = -1,
                  int occludedTo = -1) {
  test::SyntheticScene renderer(params.markers, scene);
  algo::MarkerTracker tracker(params);
  RunStats stats;
  cv::Mat bgr;
  for (int f = 0; f < frames; ++f) {
    std::array<test::MarkerPose2D, 3> poses;
    for (int i = 0; i < 3; ++i)
      poses[i] = test::SyntheticScene::pathPose(i, f, maxSpeed_px, maxTilt_rad);
    poses[algo::kElbow].visible = !(f >= occludedFrom && f < occludedTo);
    std::array<algo::MarkerQuad, 3> truth;
    renderer.render(poses, bgr, truth);
    const algo::TrackerOutput out = tracker.process(viewOf(bgr));
    stats.fullFrameDetections += out.stats.fullFrameDetections;
    for (int i = 0; i < 3; ++i) {
      const algo::MarkerObservation& m = out.markers[i];
      if (m.state == MarkerState::Detected) ++stats.detected[i];
      if (m.state == MarkerState::Tracked) ++stats.tracked[i];
      if (m.state == MarkerState::Lost) {
        ++stats.lost[i];
        continue;
      }
      if (!poses[i].visible) continue;
      const algo::Pixel c = algo::quadCentre(truth[i]);
      stats.centreError_px.push_back(std::hypot(m.centre.u - c.u, m.centre.v - c.v));
    }
    ++stats.frames;
  }
  return stats;
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[static_cast<size_t>(q * (v.size() - 1))];
}

TEST(TrackerSynthetic, SmallMovingTiltedMarkersAreLocatedInAlmostEveryFrame) {
  // ~15-22 px markers, up to 8 px/frame, tilts up to 55 degrees, blur 0.8 px, noise 3.
  const RunStats s = runVideo(algo::TrackerParams{}, test::SceneParams{}, 300, 8.0, 0.96);
  for (int i = 0; i < 3; ++i) {
    const double located = double(s.detected[i] + s.tracked[i]) / s.frames;
    std::printf("marker %d: detected %.3f tracked %.3f lost %.3f\n", i,
                double(s.detected[i]) / s.frames, double(s.tracked[i]) / s.frames,
                double(s.lost[i]) / s.frames);
    EXPECT_GE(located, 0.98) << "marker " << i;
  }
  const double median = percentile(s.centreError_px, 0.5), p95 = percentile(s.centreError_px, 0.95);
  std::printf("centre error: median %.3f px, 95%% %.3f px, max %.3f px\n", median, p95,
              percentile(s.centreError_px, 1.0));
  EXPECT_LT(median, 0.15);  // measured 0.07 px
  EXPECT_LT(p95, 0.5);      // measured 0.19 px
}

TEST(TrackerSynthetic, OcclusionGivesLostSamplesAndRecoversWithinTwoFrames) {
  const int from = 100, to = 150;
  test::SyntheticScene renderer(algo::MarkerSet{}, test::SceneParams{});
  algo::MarkerTracker tracker;
  cv::Mat bgr;
  int lostWhileHidden = 0, firstFoundAfter = -1;
  for (int f = 0; f < 200; ++f) {
    std::array<test::MarkerPose2D, 3> poses;
    for (int i = 0; i < 3; ++i) poses[i] = test::SyntheticScene::pathPose(i, f, 4.0, 0.5);
    poses[algo::kElbow].visible = !(f >= from && f < to);
    std::array<algo::MarkerQuad, 3> truth;
    renderer.render(poses, bgr, truth);
    const algo::TrackerOutput out = tracker.process(viewOf(bgr));
    const MarkerState elbow = out.markers[algo::kElbow].state;
    if (f >= from && f < to && elbow == MarkerState::Lost) ++lostWhileHidden;
    if (f >= to && firstFoundAfter < 0 && elbow != MarkerState::Lost) firstFoundAfter = f;
    if (f >= from && f < to) {
      // The other markers are not disturbed.
      EXPECT_NE(out.markers[algo::kShoulder].state, MarkerState::Lost) << "frame " << f;
      EXPECT_NE(out.markers[algo::kHand].state, MarkerState::Lost) << "frame " << f;
    }
  }
  // KLT may carry the vanished marker one frame on the background at most.
  EXPECT_GE(lostWhileHidden, to - from - 1);
  EXPECT_GE(firstFoundAfter, to);
  EXPECT_LE(firstFoundAfter, to + 1);
}

TEST(TrackerSynthetic, KltBridgesFramesBetweenSparseReanchoring) {
  // With re-anchoring every 5 frames most samples come from KLT, and stay accurate.
  algo::TrackerParams params;
  params.reanchorEvery_frames = 5;
  const RunStats s = runVideo(params, test::SceneParams{}, 200, 4.0, 0.5);
  for (int i = 0; i < 3; ++i) {
    EXPECT_GE(double(s.tracked[i]) / s.frames, 0.6) << "marker " << i;
    EXPECT_GE(double(s.detected[i] + s.tracked[i]) / s.frames, 0.98) << "marker " << i;
  }
  EXPECT_LT(percentile(s.centreError_px, 0.95), 1.0);
}

TEST(TrackerSynthetic, OpenCvDefaultParamsAreOpenCv46sDocumentedDefaults) {
  // Each field of DetectorParams travels through one mapping (aruco_detector.cpp); a field
  // paired with the wrong OpenCV member shows here as a wrong default.
  const algo::DetectorParams p = algo::opencvDefaultDetectorParams();
  EXPECT_EQ(p.adaptiveThreshWinSizeMin_px, 3);
  EXPECT_EQ(p.adaptiveThreshWinSizeMax_px, 23);
  EXPECT_EQ(p.adaptiveThreshWinSizeStep_px, 10);
  EXPECT_DOUBLE_EQ(p.adaptiveThreshConstant, 7.0);
  EXPECT_DOUBLE_EQ(p.minMarkerPerimeterRate, 0.03);
  EXPECT_DOUBLE_EQ(p.maxMarkerPerimeterRate, 4.0);
  EXPECT_DOUBLE_EQ(p.polygonalApproxAccuracyRate, 0.03);
  EXPECT_EQ(p.minDistanceToBorder_px, 3);
  EXPECT_EQ(p.cornerRefinement, algo::CornerRefinement::None);
  EXPECT_EQ(p.cornerRefinementWinSize_px, 5);
  EXPECT_EQ(p.cornerRefinementMaxIterations, 30);
  EXPECT_DOUBLE_EQ(p.cornerRefinementMinAccuracy_px, 0.1);
  EXPECT_EQ(p.perspectiveRemovePixelPerCell, 4);
  EXPECT_DOUBLE_EQ(p.perspectiveRemoveIgnoredMarginPerCell, 0.13);
  EXPECT_DOUBLE_EQ(p.maxErroneousBitsInBorderRate, 0.35);
  EXPECT_DOUBLE_EQ(p.errorCorrectionRate, 0.6);
  EXPECT_DOUBLE_EQ(p.minOtsuStdDev, 5.0);
}

TEST(TrackerSynthetic, OpenCvDefaultsMissSmallMarkersThatTunedParametersFind) {
  // The problem the tuned DetectorParams solve: whole-frame detection with OpenCV defaults on
  // 15-22 px tilted markers, every frame, against the tuned defaults.
  test::SyntheticScene renderer(algo::MarkerSet{}, test::SceneParams{});
  const algo::MarkerDetector tuned(algo::MarkerDictionary{}, algo::DetectorParams{});
  const algo::MarkerDetector stock(algo::MarkerDictionary{}, algo::opencvDefaultDetectorParams());
  int tunedFound = 0, stockFound = 0, total = 0;
  cv::Mat bgr;
  for (int f = 0; f < 120; f += 2) {
    std::array<test::MarkerPose2D, 3> poses;
    for (int i = 0; i < 3; ++i) poses[i] = test::SyntheticScene::pathPose(i, f, 8.0, 0.96);
    std::array<algo::MarkerQuad, 3> truth;
    renderer.render(poses, bgr, truth);
    auto count = [](const std::vector<algo::MarkerDetection>& found) {
      int n = 0;
      for (int id = 0; id < 3; ++id)
        n += std::any_of(found.begin(), found.end(), [id](const auto& d) { return d.id == id; });
      return n;
    };
    tunedFound += count(tuned.detect(viewOf(bgr)));
    stockFound += count(stock.detect(viewOf(bgr)));
    total += 3;
  }
  std::printf("whole-frame detection rate: tuned %.3f, OpenCV defaults %.3f\n",
              double(tunedFound) / total, double(stockFound) / total);
  EXPECT_GT(tunedFound, stockFound);
  EXPECT_GE(double(tunedFound) / total, 0.85);
}

TEST(TrackerSynthetic, BadInputIsAContractViolation) {
  algo::MarkerTracker tracker;
  EXPECT_THROW(tracker.process(algo::ImageView{}), std::invalid_argument);
  cv::Mat a(480, 640, CV_8UC3, cv::Scalar(128, 128, 128)), b(240, 320, CV_8UC3);
  tracker.process(viewOf(a));
  EXPECT_THROW(tracker.process(viewOf(b)), std::invalid_argument);
  tracker.reset();
  EXPECT_NO_THROW(tracker.process(viewOf(b)));

  algo::TrackerParams repeated;
  repeated.markers.handId = repeated.markers.elbowId;
  EXPECT_THROW(algo::MarkerTracker{repeated}, std::invalid_argument);
  algo::TrackerParams unknown;
  unknown.markers.dictionary.name = "DICT_9X9_1";
  EXPECT_THROW(algo::MarkerTracker{unknown}, std::invalid_argument);
}

}  // namespace
}  // namespace armcap
