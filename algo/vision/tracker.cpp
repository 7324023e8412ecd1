// MarkerTracker: ROI re-detection first, KLT with a forward-backward check in between (II.B).
#include <armcap/algo/tracker.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

namespace armcap::algo {

const char* toString(MarkerState state) {
  switch (state) {
    case MarkerState::Detected:
      return "detected";
    case MarkerState::Tracked:
      return "tracked";
    case MarkerState::Lost:
      return "lost";
  }
  return "?";
}

Pixel quadCentre(const MarkerQuad& q) {
  // Intersection of the diagonals q0-q2 and q1-q3 (perspective maps the square's centre
  // there). Degenerate quads fall back to the mean of the corners.
  const double d1u = q[2].u - q[0].u, d1v = q[2].v - q[0].v;
  const double d2u = q[3].u - q[1].u, d2v = q[3].v - q[1].v;
  const double denom = d1u * d2v - d1v * d2u;
  if (std::abs(denom) < 1e-9) {
    return {(q[0].u + q[1].u + q[2].u + q[3].u) / 4, (q[0].v + q[1].v + q[2].v + q[3].v) / 4};
  }
  const double t = ((q[1].u - q[0].u) * d2v - (q[1].v - q[0].v) * d2u) / denom;
  return {q[0].u + t * d1u, q[0].v + t * d1v};
}

namespace {

// What the tracker remembers about one marker between frames.
struct MarkerMemory {
  bool present = false;  // located in the previous frame
  bool everSeen = false;
  MarkerQuad quad{};                  // previous frame (present) or last known (lost)
  Pixel velocity_px{};                // centre motion per frame, for the ROI prediction
  std::vector<cv::Point2f> features;  // KLT features in the previous frame
  int framesSinceAnchor = 0;          // frames since the last detection
  int framesLost = 0;
};

double quadSide(const MarkerQuad& q) {
  double sum = 0;
  for (int k = 0; k < 4; ++k)
    sum += std::hypot(q[(k + 1) % 4].u - q[k].u, q[(k + 1) % 4].v - q[k].v);
  return sum / 4;
}

PixelRect roiAround(const MarkerQuad& q, Pixel shift, double marginSides) {
  double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
  for (const Pixel& p : q) {
    u0 = std::min(u0, p.u + shift.u);
    v0 = std::min(v0, p.v + shift.v);
    u1 = std::max(u1, p.u + shift.u);
    v1 = std::max(v1, p.v + shift.v);
  }
  const double margin = std::max(6.0, marginSides * quadSide(q));
  const int x = static_cast<int>(std::floor(u0 - margin));
  const int y = static_cast<int>(std::floor(v0 - margin));
  return {x, y, static_cast<int>(std::ceil(u1 + margin)) - x + 1,
          static_cast<int>(std::ceil(v1 + margin)) - y + 1};
}

}  // namespace

struct MarkerTracker::Impl {
  TrackerParams params;
  MarkerDetector detector;
  std::array<int, kMarkerCount> ids{};
  std::array<MarkerMemory, kMarkerCount> memory;
  cv::Mat gray, prevGray;
  cv::Mat mask;
  int width = 0, height = 0;

  Impl(const TrackerParams& p) : params(p), detector(p.markers.dictionary, p.detector) {
    ids = {p.markers.shoulderId, p.markers.elbowId, p.markers.handId};
    if (std::set<int>(ids.begin(), ids.end()).size() != ids.size() || ids[0] < 0 || ids[1] < 0 ||
        ids[2] < 0)
      throw std::invalid_argument("tracker: marker ids must be three distinct non-negative ids");
    if (p.markers.markerSize_m <= 0)
      throw std::invalid_argument("tracker: markerSize_m must be positive");
    if (p.maxFeatures < p.minTrackedPoints || p.minTrackedPoints < 1)
      throw std::invalid_argument("tracker: need 1 <= minTrackedPoints <= maxFeatures");
    if (p.kltWindow_px < 3 || p.kltPyramidLevels < 0 || p.forwardBackwardMax_px <= 0)
      throw std::invalid_argument(
          "tracker: need kltWindow_px >= 3, kltPyramidLevels >= 0, "
          "forwardBackwardMax_px > 0");
    if (p.reanchorEvery_frames < 1 || p.fullFrameSearchEvery_frames < 1 || p.roiUpsample < 1 ||
        p.roiMargin_sides < 0 || p.roiSearchFrames < 0)
      throw std::invalid_argument(
          "tracker: reanchorEvery_frames, fullFrameSearchEvery_frames and "
          "roiUpsample must be >= 1, roiMargin_sides and roiSearchFrames >= 0");
  }

  GrayView grayView() const {
    return {gray.cols, gray.rows, static_cast<int>(gray.step), gray.data};
  }

  // Seeds KLT features inside the marker quad (goodFeaturesToTrack on its bounding box).
  void seedFeatures(MarkerMemory& m) {
    std::vector<cv::Point> poly;
    for (const Pixel& p : m.quad) poly.emplace_back(cvRound(p.u), cvRound(p.v));
    cv::Rect box = cv::boundingRect(poly) & cv::Rect(0, 0, width, height);
    m.features.clear();
    if (box.width < 3 || box.height < 3) return;
    mask.create(box.size(), CV_8UC1);
    mask.setTo(0);
    for (cv::Point& p : poly) p -= box.tl();
    cv::fillConvexPoly(mask, poly, 255);
    cv::goodFeaturesToTrack(gray(box), m.features, params.maxFeatures, params.featureQuality,
                            params.featureMinDistance_px, mask, 3);
    for (cv::Point2f& f : m.features) f += cv::Point2f(box.tl());
  }

  bool tryRoiDetection(int index, MarkerMemory& m, double marginSides, MarkerObservation& out,
                       TrackerFrameStats& stats) {
    const PixelRect roi = roiAround(m.quad, m.velocity_px, marginSides);
    ++stats.roiDetections;
    const GrayView view = grayView();
    for (const MarkerDetection& d : detector.detect(view, &roi, params.roiUpsample)) {
      if (d.id != ids[index]) continue;
      accept(m, d.corners, MarkerState::Detected, out);
      return true;
    }
    return false;
  }

  // KLT from the previous frame with the forward-backward check; true when enough survive.
  bool tryKlt(MarkerMemory& m, MarkerObservation& out, TrackerFrameStats& stats) {
    if (m.features.size() < static_cast<size_t>(params.minTrackedPoints) || prevGray.empty())
      return false;
    ++stats.kltMarkers;
    std::vector<cv::Point2f> next, back;
    std::vector<uint8_t> statusForward, statusBackward;
    std::vector<float> err;
    const cv::Size window(params.kltWindow_px, params.kltWindow_px);
    const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.03);
    // LK on a crop around the marker only: calcOpticalFlowPyrLK builds the pyramids of both
    // images it is given, which on whole 640x480 frames cost several times the tracking.
    const double reach =
        std::max(2.0 * quadSide(m.quad), double(params.kltWindow_px << params.kltPyramidLevels)) +
        std::hypot(m.velocity_px.u, m.velocity_px.v);
    cv::Rect2d span = cv::boundingRect(m.features);
    cv::Rect crop(cvFloor(span.x - reach), cvFloor(span.y - reach),
                  cvCeil(span.width + 2 * reach) + 1, cvCeil(span.height + 2 * reach) + 1);
    crop &= cv::Rect(0, 0, width, height);
    if (crop.width < params.kltWindow_px || crop.height < params.kltWindow_px) return false;
    const cv::Point2f origin(static_cast<float>(crop.x), static_cast<float>(crop.y));
    std::vector<cv::Point2f> start(m.features);
    for (cv::Point2f& p : start) p -= origin;
    cv::calcOpticalFlowPyrLK(prevGray(crop), gray(crop), start, next, statusForward, err, window,
                             params.kltPyramidLevels, criteria);
    cv::calcOpticalFlowPyrLK(gray(crop), prevGray(crop), next, back, statusBackward, err, window,
                             params.kltPyramidLevels, criteria);
    for (cv::Point2f& p : next) p += origin;
    for (cv::Point2f& p : back) p += origin;
    std::vector<cv::Point2f> from, to;
    for (size_t i = 0; i < next.size(); ++i) {
      if (!statusForward[i] || !statusBackward[i]) continue;
      if (cv::norm(back[i] - m.features[i]) > params.forwardBackwardMax_px) continue;
      from.push_back(m.features[i]);
      to.push_back(next[i]);
    }
    if (from.size() < static_cast<size_t>(params.minTrackedPoints)) return false;
    // The paper's KLT "estimates the consistency of affine transformations between two
    // consecutive sets of tracked points": a full affine with enough points, else a
    // similarity, both with RANSAC so that a few bad tracks do not move the quad.
    std::vector<uint8_t> inliers;
    cv::Mat affine = from.size() >= 6
                         ? cv::estimateAffine2D(from, to, inliers, cv::RANSAC, 1.0)
                         : cv::estimateAffinePartial2D(from, to, inliers, cv::RANSAC, 1.0);
    if (affine.empty()) return false;
    std::vector<cv::Point2f> kept;
    for (size_t i = 0; i < to.size(); ++i)
      if (inliers[i]) kept.push_back(to[i]);
    if (kept.size() < static_cast<size_t>(params.minTrackedPoints)) return false;
    MarkerQuad quad;
    for (int k = 0; k < 4; ++k) {
      const double u = m.quad[k].u, v = m.quad[k].v;
      quad[k] = {
          affine.at<double>(0, 0) * u + affine.at<double>(0, 1) * v + affine.at<double>(0, 2),
          affine.at<double>(1, 0) * u + affine.at<double>(1, 1) * v + affine.at<double>(1, 2)};
    }
    const int trackedPoints = static_cast<int>(kept.size());
    accept(m, quad, MarkerState::Tracked, out);
    m.features = std::move(kept);
    out.trackedPoints = trackedPoints;
    return true;
  }

  void accept(MarkerMemory& m, const MarkerQuad& quad, MarkerState state, MarkerObservation& out) {
    const Pixel before = quadCentre(m.quad);
    const Pixel now = quadCentre(quad);
    m.velocity_px = m.present ? Pixel{now.u - before.u, now.v - before.v} : Pixel{};
    m.quad = quad;
    m.present = true;
    m.everSeen = true;
    m.framesLost = 0;
    out.state = state;
    out.corners = quad;
    out.centre = now;
    if (state == MarkerState::Detected) {
      m.framesSinceAnchor = 0;
      seedFeatures(m);
      out.trackedPoints = static_cast<int>(m.features.size());
    } else {
      ++m.framesSinceAnchor;
    }
  }

  TrackerOutput process(const ImageView& image) {
    if (image.empty() || image.strideBytes < 3 * image.width)
      throw std::invalid_argument("MarkerTracker::process: empty image or stride < 3 * width");
    if (width != 0 && (image.width != width || image.height != height))
      throw std::invalid_argument("MarkerTracker::process: frame size changed from " +
                                  std::to_string(width) + "x" + std::to_string(height) + " to " +
                                  std::to_string(image.width) + "x" + std::to_string(image.height) +
                                  " (reset() between videos)");
    width = image.width;
    height = image.height;
    std::swap(gray, prevGray);
    const cv::Mat bgr(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.bgr),
                      static_cast<size_t>(image.strideBytes));
    cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);

    TrackerOutput out;
    bool needFullFrame = false;
    std::array<bool, kMarkerCount> wantFullFrame{};
    for (int i = 0; i < kMarkerCount; ++i) {
      MarkerMemory& m = memory[i];
      MarkerObservation& obs = out.markers[i];
      if (m.present) {
        const bool reanchor = m.framesSinceAnchor + 1 >= params.reanchorEvery_frames;
        bool roiTried = false;
        if (reanchor) {
          roiTried = true;
          if (tryRoiDetection(i, m, params.roiMargin_sides, obs, out.stats)) continue;
        }
        if (tryKlt(m, obs, out.stats)) continue;
        if (!roiTried && tryRoiDetection(i, m, params.roiMargin_sides, obs, out.stats)) continue;
        // Lost now: remember where it was for the ROI search of the next frames.
        m.present = false;
        m.features.clear();
        m.framesLost = 0;
      } else if (m.everSeen && m.framesLost < params.roiSearchFrames) {
        m.velocity_px = {};
        if (tryRoiDetection(i, m, 2 * params.roiMargin_sides + 1, obs, out.stats)) continue;
      }
      wantFullFrame[i] = !m.everSeen || m.framesLost % params.fullFrameSearchEvery_frames == 0;
      needFullFrame = needFullFrame || wantFullFrame[i];
    }
    if (needFullFrame) {
      out.stats.fullFrameDetections = 1;
      const std::vector<MarkerDetection> found = detector.detect(grayView());
      for (int i = 0; i < kMarkerCount; ++i) {
        if (!wantFullFrame[i]) continue;
        for (const MarkerDetection& d : found) {
          if (d.id != ids[i]) continue;
          accept(memory[i], d.corners, MarkerState::Detected, out.markers[i]);
          break;
        }
      }
    }
    for (int i = 0; i < kMarkerCount; ++i)
      if (out.markers[i].state == MarkerState::Lost) ++memory[i].framesLost;
    return out;
  }
};

MarkerTracker::MarkerTracker(const TrackerParams& params) : impl_(std::make_unique<Impl>(params)) {}
MarkerTracker::~MarkerTracker() = default;
MarkerTracker::MarkerTracker(MarkerTracker&&) noexcept = default;
MarkerTracker& MarkerTracker::operator=(MarkerTracker&&) noexcept = default;

TrackerOutput MarkerTracker::process(const ImageView& image) { return impl_->process(image); }

void MarkerTracker::reset() {
  impl_->memory = {};
  impl_->gray.release();
  impl_->prevGray.release();
  impl_->width = impl_->height = 0;
}

const TrackerParams& MarkerTracker::params() const { return impl_->params; }

}  // namespace armcap::algo
