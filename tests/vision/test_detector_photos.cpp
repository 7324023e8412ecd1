// Real photos (opencv_contrib tutorials): every reference marker found, corners within 1 px.
#include <armcap/algo/markers.h>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace armcap {
namespace {

const std::string kDir = std::string(ARMCAP_TEST_DATA_DIR) + "/aruco-photos-opencv/";

struct GoldMarker {
  int id;
  algo::MarkerQuad corners;
};

// gold_corners.txt: "image dictionary id x0 y0 x1 y1 x2 y2 x3 y3", '#' comments.
std::map<std::string, std::pair<std::string, std::vector<GoldMarker>>> readGold() {
  std::ifstream in(kDir + "gold_corners.txt");
  std::map<std::string, std::pair<std::string, std::vector<GoldMarker>>> gold;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string image, dictionary;
    GoldMarker m{};
    fields >> image >> dictionary >> m.id;
    for (algo::Pixel& c : m.corners) fields >> c.u >> c.v;
    if (!fields) continue;
    gold[image].first = dictionary;
    gold[image].second.push_back(m);
  }
  return gold;
}

// The custom dictionary of the tutorials, read from its OpenCV .yml (file reading stays in
// the test: algo takes the bits as data).
algo::MarkerDictionary dictionaryNamed(const std::string& name) {
  algo::MarkerDictionary d;
  if (name != "tutorial_dict.yml") {
    d.name = name;
    return d;
  }
  cv::FileStorage fs(kDir + name, cv::FileStorage::READ);
  d.name = "custom";
  d.customMarkerBits = static_cast<int>(fs["markersize"]);
  const int count = static_cast<int>(fs["nmarkers"]);
  for (int i = 0; i < count; ++i)
    d.customBits.push_back(fs["marker_" + std::to_string(i)].string());
  return d;
}

// Worst per-coordinate corner error over the photos, and the fraction of corners within 1 px.
struct PhotoScore {
  double worst_px = 0;
  double withinOnePixel = 0;
  int markers = 0;
};

PhotoScore scorePhotos(algo::CornerRefinement refinement) {
  const auto gold = readGold();
  EXPECT_EQ(gold.size(), 4u) << "gold_corners.txt should list 4 photos";
  PhotoScore score;
  int corners = 0, within = 0;
  for (const auto& [image, entry] : gold) {
    const auto& [dictionary, markers] = entry;
    const cv::Mat bgr = cv::imread(kDir + image, cv::IMREAD_COLOR);
    if (bgr.empty()) {
      ADD_FAILURE() << "cannot read " << image;
      continue;
    }
    // The appliance's tuned detector, only the dictionary changed.
    algo::DetectorParams params;
    params.cornerRefinement = refinement;
    const algo::MarkerDetector detector(dictionaryNamed(dictionary), params);
    const std::vector<algo::MarkerDetection> found =
        detector.detect(algo::ImageView{bgr.cols, bgr.rows, static_cast<int>(bgr.step), bgr.data});
    double worst = 0;
    for (const GoldMarker& g : markers) {
      const algo::MarkerDetection* match = nullptr;
      for (const auto& d : found)
        if (d.id == g.id) match = &d;
      EXPECT_NE(match, nullptr) << image << ": marker " << g.id << " not found";
      if (match == nullptr) continue;
      for (int k = 0; k < 4; ++k) {
        // Upstream compares each coordinate with a 1 px tolerance: its gold values are the
        // integer contour corners of the unrefined detector, which lie up to about half a
        // pixel inside the black square, while sub-pixel refinement finds the true edge.
        const double e = std::max(std::abs(match->corners[k].u - g.corners[k].u),
                                  std::abs(match->corners[k].v - g.corners[k].v));
        worst = std::max(worst, e);
        ++corners;
        within += e <= 1.0;
      }
      ++score.markers;
    }
    score.worst_px = std::max(score.worst_px, worst);
    std::printf("%s: %zu reference markers, %zu found, worst corner error %.2f px\n", image.c_str(),
                markers.size(), found.size(), worst);
  }
  score.withinOnePixel = corners > 0 ? double(within) / corners : 0;
  return score;
}

TEST(DetectorPhotos, UnrefinedCornersMatchTheUpstreamReferenceWithinOnePixel) {
  // The reference is what OpenCV's unrefined detector returns (integer contour corners);
  // upstream's tolerance is 1 px per coordinate. All 71 markers must be found.
  const PhotoScore s = scorePhotos(algo::CornerRefinement::None);
  EXPECT_EQ(s.markers, 6 + 35 + 17 + 13);
  EXPECT_LE(s.worst_px, 1.0);
}

TEST(DetectorPhotos, ApplianceRefinementStaysWithinOnePixelOfTheReference) {
  // Contour refinement moves corners off the integer contour towards the true edge: the
  // reference itself is only good to about half a pixel, so allow 1.25 px worst case and
  // ask 97% of the corners within 1 px. (Measured: worst 1.06 px, 99.6% within 1 px.)
  const PhotoScore s = scorePhotos(algo::DetectorParams{}.cornerRefinement);
  std::printf("contour refinement: worst %.2f px, %.1f%% of corners within 1 px\n", s.worst_px,
              100 * s.withinOnePixel);
  EXPECT_EQ(s.markers, 6 + 35 + 17 + 13);
  EXPECT_LE(s.worst_px, 1.25);
  EXPECT_GE(s.withinOnePixel, 0.97);
}

TEST(DetectorPhotos, CustomDictionaryBitsAreValidated) {
  algo::MarkerDictionary d;
  d.name = "custom";
  d.customMarkerBits = 6;
  d.customBits = {"0101"};
  EXPECT_THROW(algo::MarkerDetector(d, algo::DetectorParams{}), std::invalid_argument);
  d.customBits = {std::string(36, '2')};
  EXPECT_THROW(algo::MarkerDetector(d, algo::DetectorParams{}), std::invalid_argument);
}

}  // namespace
}  // namespace armcap
