// The Kinect v1 flaws applied to a ray-cast image: depth noise, quantisation, holes, colour.
//
// Magnitudes (SimEffects defaults) come from the real frames in tests/data, measured by
// tests/sim/measure_kinect_frames.cpp (ctest -R KinectFrames -V prints these numbers):
//  - pcl-kinect-frames/grabber_sequence (PrimeSense, 0.67-1.73 m): 88.3% valid; distinct
//    depths 3.0 mm apart at 1 m, as a 1/8 px disparity step with f b = 580 px x 0.075 m
//    predicts (2.87 mm; Khoshelham & Elberink 2012 give the same model).
//  - tum-frame: 174 distinct depths over 1.46-9.33 m, where 1/8 px levels allow 200.
//  - residual of a plane fitted to smooth 5x5 patches: 0.68 mm at 0.6-0.9 m, 1.22 mm at
//    0.9-1.2 m, 1.93 mm at 1.2-1.8 m (grabber), 2.97 / 4.14 mm at 1.2-1.8 / 1.8-2.8 m
//    (five_people). Mostly quantisation: the per-pixel noise left is ~0.03 px of
//    disparity (0.8 mm at 1.05 m). The rest of Khoshelham & Elberink's 1.5 mm at 1 m
//    (0.067 px) is smooth over the correlation window: disparityNoise_px on an 8 px grid.
//    The simulator measured the same way: 2.47 mm at 1.2-1.8 m (the markers' range),
//    7.25 mm at 1.8-2.8 m (its wall at 2.6 m: noisier than the real 4.14 mm).
//  - five_people: silhouette holes mostly on the left of the nearer surface (5568 vs 3290
//    px), as a projector to the right of the IR camera casts them; 77.8% valid (a deep
//    corridor). The grabber frames' few edges show the other side (a mirrored stream?).
// The grabber frames' 3-frame ranges (6 / 15 / 24 mm at 0.6-0.9 / 0.9-1.2 / 1.2-1.8 m) come
// from a moving hand-held camera and only bound the temporal noise from above.
#include "sim_internal.h"

#include <algorithm>
#include <cmath>
#include <mutex>

namespace armcap::hal {

SimEffects SimEffects::ideal() {
  SimEffects e;
  e.depthNoise = false;
  e.depthQuantisation = false;
  e.projectorShadows = false;
  e.edgeDropout = false;
  e.randomDropout = 0;
  e.inkDropout = false;
  e.colourNoise = false;
  e.motionBlur = false;
  e.exposureDrift = false;
  e.irregularTiming = false;
  return e;
}

SimFrameClock::SimFrameClock(const SimEffects& effects, uint64_t seed)
    : effects_(effects), state_(simdetail::mix64(seed ^ 0x636c6f636bull)) {}

double SimFrameClock::next() {
  const double period_s = 1.0 / std::max(1.0, effects_.nominalRate_Hz);
  if (!effects_.irregularTiming) return static_cast<double>(slot_++) * period_s;
  simdetail::FastRandom random(state_);
  state_ = random.next();
  // A Kinect sometimes loses frames (USB bandwidth, host load): the next one comes a whole
  // period later. At most 4 in a row, as seen in long OpenNI sessions.
  if (slot_ > 0)
    for (int dropped = 0; dropped < 4 && random.uniform() < effects_.dropProbability; ++dropped)
      ++slot_;
  double t_s = static_cast<double>(slot_) * period_s;
  if (slot_ > 0)
    t_s += std::clamp(effects_.timingJitter_s * random.normal(), -0.35 * period_s, 0.35 * period_s);
  t_s = std::max(t_s, last_s_ + 0.25 * period_s);
  last_s_ = t_s;
  ++slot_;
  return t_s;
}

namespace simdetail {
namespace {

// 8192 standard normal samples: per-pixel noise needs ~1.2 million draws a frame, too many
// for Box-Muller at 30 Hz; indexing a table with fast random bits is plenty for image noise.
const std::vector<float>& normalTable() {
  static const std::vector<float> table = [] {
    std::vector<float> t(8192);
    FastRandom random(20121214);
    for (float& v : t) v = static_cast<float>(random.normal());
    return t;
  }();
  return table;
}

// Does marker `id`'s black ink return no depth during the half-second episode around time_s?
// Laser toner absorbs the Kinect's 830 nm pattern on some prints and viewing angles.
bool inkEpisode(const SimEffects& e, uint64_t sceneSeed, int id, double time_s) {
  const auto episode = static_cast<int64_t>(std::floor(time_s / 0.5));
  FastRandom random(sceneSeed ^ mix64(static_cast<uint64_t>(id) * 977 + 13) ^
                    mix64(static_cast<uint64_t>(episode)));
  return random.uniform() < e.inkDropoutProbability;
}

}  // namespace

void makeDepth(const SimEffects& e, const Intrinsics& k, uint64_t frameSeed, uint64_t sceneSeed,
               double time_s, const Raster& raster, std::vector<uint16_t>& depth) {
  const int w = k.width, h = k.height;
  const size_t count = static_cast<size_t>(w) * h;
  std::vector<float> z(count, 0.0f);
  for (size_t i = 0; i < count; ++i) {
    const float zi = raster.depth_m[i];
    z[i] = (zi == kNoHit || zi < e.minRange_m || zi > e.maxRange_m) ? 0.0f : zi;
  }
  std::vector<uint8_t> hole(count, 0);
  FastRandom random(frameSeed ^ 0x6465707468ull);

  if (e.projectorShadows) {
    // The projector at (b, 0, 0) sees point (x, y, z) in image column s = u - fx b / z of the
    // same row. A pixel is lit only if no nearer surface maps to a smaller s to its right:
    // scan each row right to left keeping the running minimum of s.
    const double fb = k.fx * e.baseline_m;
    for (int v = 0; v < h; ++v) {
      double runningMin = 1e30;
      for (int u = w - 1; u >= 0; --u) {
        const size_t i = static_cast<size_t>(v) * w + u;
        if (z[i] <= 0) continue;
        const double s = u - fb / z[i];
        if (s > runningMin + 0.25)
          hole[i] = 1;
        else
          runningMin = std::min(runningMin, s);
      }
    }
  }
  if (e.edgeDropout) {
    // The Kinect's correlation window straddles depth jumps and often returns nothing there.
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const size_t i = static_cast<size_t>(v) * w + u;
        if (z[i] <= 0) continue;
        bool edge = false;
        if (u + 1 < w && std::abs(z[i] - z[i + 1]) > e.edgeJump_m) edge = true;
        if (u > 0 && std::abs(z[i] - z[i - 1]) > e.edgeJump_m) edge = true;
        if (v + 1 < h && std::abs(z[i] - z[i + w]) > e.edgeJump_m) edge = true;
        if (v > 0 && std::abs(z[i] - z[i - w]) > e.edgeJump_m) edge = true;
        if (edge && random.uniform() < e.edgeDropoutProbability) hole[i] = 1;
      }
    }
  }
  bool inkGone[128] = {};
  if (e.inkDropout)
    for (int id = 0; id < 128; ++id) inkGone[id] = inkEpisode(e, sceneSeed, id, time_s);

  const std::vector<float>& normals = normalTable();
  const double fbIr = e.irFocal_px * e.baseline_m;  // disparity d = f b / z, px
  // The smooth part of the disparity noise: normals on a grid every noiseCell_px pixels,
  // bilinearly interpolated (rescaled so that its sigma stays disparityNoise_px).
  const int cell = std::max(1, e.noiseCell_px);
  const int gridW = w / cell + 2, gridH = h / cell + 2;
  std::vector<float> grid;
  std::vector<float> rowNoise(static_cast<size_t>(w));
  if (e.depthNoise) {
    grid.resize(static_cast<size_t>(gridW) * gridH);
    for (float& g : grid) g = static_cast<float>(random.normal());
  }
  // A bilinear blend of independent normals has a smaller sigma, lowest mid-cell; on
  // average over the cell its variance is (2/3)^2 of the nodes'.
  const float smoothScale = static_cast<float>(e.disparityNoise_px * 1.5);
  depth.assign(count, 0);
  for (size_t i = 0; i < count; ++i) {
    const int u = static_cast<int>(i % w);
    if (e.depthNoise && u == 0) {
      const int v = static_cast<int>(i / w);
      const int gy = v / cell;
      const float fy = static_cast<float>(v % cell) / cell;
      for (int x = 0; x < w; ++x) {
        const int gx = x / cell;
        const float fx = static_cast<float>(x % cell) / cell;
        const float* g0 = &grid[static_cast<size_t>(gy) * gridW + gx];
        const float* g1 = g0 + gridW;
        rowNoise[x] = smoothScale * ((1 - fy) * ((1 - fx) * g0[0] + fx * g0[1]) +
                                     fy * ((1 - fx) * g1[0] + fx * g1[1]));
      }
    }
    if (z[i] <= 0 || hole[i]) continue;
    const uint64_t bits = random.next();
    if (e.randomDropout > 0 && static_cast<double>(bits & 0xffff) < e.randomDropout * 65536.0)
      continue;
    if (e.inkDropout && raster.ink[i] >= 0.5f && raster.inkMarker[i] >= 0 &&
        inkGone[raster.inkMarker[i]])
      continue;
    double zi = z[i];
    if (e.depthNoise || e.depthQuantisation) {
      double d = fbIr / zi;
      if (e.depthNoise) d += rowNoise[u] + e.pixelDisparityNoise_px * normals[bits >> 51];
      if (e.depthQuantisation) d = std::round(d / e.disparityStep_px) * e.disparityStep_px;
      if (d <= 0) continue;
      zi = fbIr / d;
    }
    const long units = static_cast<long>(zi * 1000.0 + 0.5);
    depth[i] = static_cast<uint16_t>(std::clamp<long>(units, 1, 65535));
  }
}

void makeColour(const SimEffects& e, uint64_t frameSeed, uint64_t sceneSeed, double time_s,
                const Raster& raster, std::vector<uint8_t>& bgr) {
  // The camera's response: 8-bit sRGB-like gamma 1/2.2 over linear radiance, as a table.
  static const std::vector<float> gamma = [] {
    std::vector<float> t(4097);
    for (size_t i = 0; i < t.size(); ++i) t[i] = 255.0f * std::pow(i / 4096.0f, 1.0f / 2.2f);
    return t;
  }();
  double gain = 1.0;
  if (e.exposureDrift) {
    // Auto-exposure hunting: two slow sinusoids with phases from the seed.
    FastRandom random(sceneSeed ^ 0x6761696eull);
    const double p1 = 6.283185307179586 * random.uniform(),
                 p2 = 6.283185307179586 * random.uniform();
    gain += e.exposureDriftAmplitude * (0.6 * std::sin(6.283185307179586 * time_s / 11.0 + p1) +
                                        0.4 * std::sin(6.283185307179586 * time_s / 4.3 + p2));
  }
  const size_t count = raster.depth_m.size();
  bgr.resize(3 * count);
  const std::vector<float>& normals = normalTable();
  FastRandom random(frameSeed ^ 0x636f6c6f7572ull);
  const float sigma = e.colourNoise ? static_cast<float>(e.colourNoise_levels) : 0.0f;
  const float g = static_cast<float>(gain);
  for (size_t i = 0; i < count; ++i) {
    const uint64_t bits = sigma > 0 ? random.next() : 0;
    for (int ch = 0; ch < 3; ++ch) {
      const float lin = std::clamp(g * raster.rgb[3 * i + ch], 0.0f, 1.0f);
      float value = gamma[static_cast<size_t>(lin * 4096.0f)];
      if (sigma > 0) value += sigma * normals[(bits >> (13 * ch)) & 8191];
      // OpenCV order: BGR.
      bgr[3 * i + (2 - ch)] = static_cast<uint8_t>(std::clamp(value + 0.5f, 0.0f, 255.0f));
    }
  }
}

}  // namespace simdetail
}  // namespace armcap::hal
