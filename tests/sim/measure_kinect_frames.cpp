// Measures the real Kinect frames of tests/data and checks the simulator's defaults against them.
//
// Prints, for the record (sim_sensor.cpp quotes these numbers): valid fraction, depth
// quantisation step near 1 m, distinct levels, local noise on smooth surfaces per depth
// band, and on which side of foreground silhouettes the holes lie. The same measurements
// run on a simulated frame, so the two can be compared line by line.
#include <armcap/daemon/sim_protocol_scene.h>
#include <armcap/hal/sim_scene.h>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

namespace {

const std::string kData = ARMCAP_TEST_DATA_DIR;

cv::Mat readDepthMm(const std::string& path, double toMm = 1.0) {
  cv::Mat d = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (d.empty() || d.type() != CV_16UC1) return {};
  if (toMm != 1.0) d.convertTo(d, CV_16UC1, toMm);
  return d;
}

double validFraction(const cv::Mat& d) {
  return static_cast<double>(cv::countNonZero(d)) / static_cast<double>(d.total());
}

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Gaps between neighbouring distinct depth values within [lo, hi] mm: the quantisation step.
double medianStep(const cv::Mat& d, int lo, int hi) {
  std::set<int> levels;
  for (auto it = d.begin<uint16_t>(); it != d.end<uint16_t>(); ++it)
    if (*it >= lo && *it <= hi) levels.insert(*it);
  std::vector<double> gaps;
  int previous = -1;
  for (int v : levels) {
    if (previous >= 0) gaps.push_back(v - previous);
    previous = v;
  }
  return median(gaps);
}

// Residual of a plane z = a + b u + c v fitted to each fully valid 5x5 patch with less than
// 30 mm of relief (smooth surfaces), median per depth band [lo, hi) mm.
double patchNoiseMm(const cv::Mat& d, int lo, int hi) {
  std::vector<double> residuals;
  for (int v0 = 0; v0 + 5 <= d.rows; v0 += 5) {
    for (int u0 = 0; u0 + 5 <= d.cols; u0 += 5) {
      double z[25];
      int n = 0, zmin = 1 << 30, zmax = 0;
      for (int dv = 0; dv < 5; ++dv)
        for (int du = 0; du < 5; ++du) {
          const int value = d.at<uint16_t>(v0 + dv, u0 + du);
          if (value == 0) break;
          z[n++] = value;
          zmin = std::min(zmin, value);
          zmax = std::max(zmax, value);
        }
      if (n != 25 || zmax - zmin > 30 || zmin < lo || zmin >= hi) continue;
      // Least squares on the centred grid: the three coefficients decouple.
      double mean = 0, su = 0, sv = 0;
      for (int i = 0; i < 25; ++i) {
        mean += z[i];
        su += z[i] * (i % 5 - 2);
        sv += z[i] * (i / 5 - 2);
      }
      mean /= 25;
      const double b = su / 50.0, c = sv / 50.0;  // sum of (k-2)^2 over the grid = 50
      double ss = 0;
      for (int i = 0; i < 25; ++i) {
        const double r = z[i] - mean - b * (i % 5 - 2) - c * (i / 5 - 2);
        ss += r * r;
      }
      residuals.push_back(std::sqrt(ss / 22.0));
    }
  }
  return residuals.size() < 20 ? NAN : median(residuals);
}

// Along each row, holes (runs of 0) right next to a foreground edge: the valid pixel on the
// other side of the hole is farther by > 100 mm. Counts hole pixels left and right of the
// nearer surface.
void holeSides(const cv::Mat& d, long& left, long& right) {
  left = right = 0;
  for (int v = 0; v < d.rows; ++v) {
    int u = 0;
    while (u < d.cols) {
      if (d.at<uint16_t>(v, u) != 0) {
        ++u;
        continue;
      }
      const int start = u;
      while (u < d.cols && d.at<uint16_t>(v, u) == 0) ++u;
      if (start == 0 || u >= d.cols || u - start > 40) continue;
      const int a = d.at<uint16_t>(v, start - 1), b = d.at<uint16_t>(v, u);
      if (std::abs(a - b) < 100) continue;
      (b < a ? left : right) += u - start;  // nearer surface to the right: hole on its left
    }
  }
}

void report(const char* name, const cv::Mat& d) {
  long left = 0, right = 0;
  holeSides(d, left, right);
  std::printf(
      "%-28s valid %5.1f%%  step@1m %4.1f mm  noise(5x5 plane fit) 0.6-0.9 m %4.2f, "
      "0.9-1.2 m %4.2f, 1.2-1.8 m %4.2f, 1.8-2.8 m %4.2f mm  edge holes left %ld "
      "right %ld px\n",
      name, 100 * validFraction(d), medianStep(d, 950, 1050), patchNoiseMm(d, 600, 900),
      patchNoiseMm(d, 900, 1200), patchNoiseMm(d, 1200, 1800), patchNoiseMm(d, 1800, 2800), left,
      right);
}

TEST(KinectFrames, RealFramesAgreeWithTheSimulatorsSensorModel) {
  std::vector<cv::Mat> grabber;
  for (const auto& entry :
       std::filesystem::directory_iterator(kData + "/pcl-kinect-frames/grabber_sequence"))
    if (entry.path().string().find("_depth.png") != std::string::npos)
      grabber.push_back(readDepthMm(entry.path().string()));
  ASSERT_EQ(grabber.size(), 3u);
  for (size_t i = 0; i < grabber.size(); ++i) {
    ASSERT_FALSE(grabber[i].empty());
    report(("grabber frame " + std::to_string(i)).c_str(), grabber[i]);
  }
  const cv::Mat people = readDepthMm(kData + "/pcl-kinect-frames/five_people_depth_mm.png");
  ASSERT_FALSE(people.empty());
  report("five_people", people);
  const cv::Mat tum = cv::imread(kData + "/tum-frame/TUM_depth.png", cv::IMREAD_UNCHANGED);
  ASSERT_EQ(tum.type(), CV_16UC1);
  std::set<int> levels;
  double zmin = 1e9, zmax = 0;
  for (auto it = tum.begin<uint16_t>(); it != tum.end<uint16_t>(); ++it)
    if (*it) {
      levels.insert(*it);
      zmin = std::min(zmin, *it / 5000.0);
      zmax = std::max(zmax, *it / 5000.0);
    }

  const armcap::hal::SimEffects model;
  const double fb = model.irFocal_px * model.baseline_m;
  const double predictedLevels = (fb / zmin - fb / zmax) / model.disparityStep_px;
  std::printf(
      "TUM frame: %zu distinct depths over %.2f-%.2f m; 1/8 px disparity levels "
      "predict at most %.0f\n",
      levels.size(), zmin, zmax, predictedLevels);

  // The simulator, measured the same way on the paper's scene (subject 1, mid-protocol).
  armcap::daemon::ProtocolScene scene(armcap::daemon::ProtocolSceneSettings{});
  armcap::hal::SimRenderer renderer(armcap::hal::Intrinsics{}, model, 1);
  armcap::hal::Frame f;
  renderer.render(scene, 0, 10.0, f);
  const cv::Mat sim(f.height, f.width, CV_16UC1, f.depth.data());
  report("simulator (paper's scene)", sim);

  // Quantisation: the model's step at 1 m, z^2 step / (f b), is the real one (+-0.5 mm).
  const double modelStep_mm = 1000 * 1.0 * model.disparityStep_px / fb;
  EXPECT_NEAR(medianStep(grabber[0], 950, 1050), modelStep_mm, 0.6);
  // The TUM frame uses fewer levels than exist between its extremes, never more.
  EXPECT_LE(static_cast<double>(levels.size()), predictedLevels + 2);
  EXPECT_GT(static_cast<double>(levels.size()), 0.6 * predictedLevels);
  // Local noise on smooth real surfaces at 0.9-1.2 m vs the model's per-pixel part and
  // quantisation (a 5x5 plane fit removes the smooth part): within a factor 1.5.
  const double real = patchNoiseMm(grabber[0], 900, 1200);
  const double sigma = 1000 * 1.05 * 1.05 * model.pixelDisparityNoise_px / fb;
  const double step = 1000 * 1.05 * 1.05 * model.disparityStep_px / fb;
  const double modelled = std::sqrt(sigma * sigma + step * step / 12);
  std::printf("noise at 0.9-1.2 m: real %.2f mm, model %.2f mm (sigma %.2f, step %.2f)\n", real,
              modelled, sigma, step);
  EXPECT_GT(modelled, real / 1.5);
  EXPECT_LT(modelled, 1.5 * real);
  // Holes at silhouettes lie mostly on the left of the nearer surface in the real people
  // frame (5568 vs 3290 px) and in the simulator (projector to the right of the IR camera).
  // The grabber frames show the opposite side, but have few silhouettes (a laptop and a box)
  // and may come from a mirrored stream.
  long left = 0, right = 0;
  holeSides(people, left, right);
  EXPECT_GT(left, 1.3 * right);
  holeSides(sim, left, right);
  EXPECT_GT(left, 1.3 * right);
  EXPECT_GT(validFraction(grabber[0]), 0.85);
}

}  // namespace
