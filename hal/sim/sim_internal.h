// Private pieces shared by the simulator's renderer, sensor model and camera (hal/sim only).
#pragma once

#include <armcap/hal/sim_scene.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace armcap::hal::simdetail {

inline SimVec3 operator+(SimVec3 a, SimVec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline SimVec3 operator-(SimVec3 a, SimVec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline SimVec3 operator*(double s, SimVec3 a) { return {s * a.x, s * a.y, s * a.z}; }
inline double dot(SimVec3 a, SimVec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline SimVec3 cross(SimVec3 a, SimVec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double norm(SimVec3 a) { return std::sqrt(dot(a, a)); }
inline SimVec3 normalised(SimVec3 a) {
  const double n = norm(a);
  return n > 0 ? (1.0 / n) * a : a;
}

inline constexpr float kNoHit = std::numeric_limits<float>::infinity();

/// A rectangle of pixels [x0, x1) x [y0, y1).
struct PixelRect {
  int x0 = 0;
  int y0 = 0;
  int x1 = 0;
  int y1 = 0;
  bool empty() const { return x1 <= x0 || y1 <= y0; }
  int width() const { return x1 - x0; }
  int height() const { return y1 - y0; }
};

inline PixelRect unite(const PixelRect& a, const PixelRect& b) {
  if (a.empty()) return b;
  if (b.empty()) return a;
  return {std::min(a.x0, b.x0), std::min(a.y0, b.y0), std::max(a.x1, b.x1), std::max(a.y1, b.y1)};
}

/// What the ray caster produced for a rectangle of the image, before any sensor flaw.
struct Raster {
  PixelRect rect;
  std::vector<float> rgb;         ///< 3 per pixel, linear radiance (reflectance x light)
  std::vector<float> depth_m;     ///< z along the optical axis; kNoHit where nothing
  std::vector<float> ink;         ///< fraction of the pixel covered by black marker ink
  std::vector<int8_t> inkMarker;  ///< id of the marker whose ink that is, -1 for none
};

/// Ray-casts snapshot into raster.rect (sized here). markerSamples n gives n x n samples per
/// marker pixel. draw, when given, selects primitives by their index in the order of
/// primitiveRects(); base, when given, is a full-image raster of what was already drawn
/// (the still layer) that the rectangle starts from instead of empty.
void rasterise(const SimSnapshot& snapshot, const Intrinsics& intrinsics, int markerSamples,
               Raster& raster, const std::vector<bool>* draw = nullptr,
               const Raster* base = nullptr);

/// Screen rectangles, clipped to the image, of every primitive of snapshot in the order
/// planes, boxes, ellipsoids, capsules, markers.
std::vector<PixelRect> primitiveRects(const SimSnapshot& snapshot, const Intrinsics& intrinsics);

/// Flags, in the same order as primitiveRects(), whether primitive i differs between a and b.
std::vector<bool> primitivesMoved(const SimSnapshot& a, const SimSnapshot& b);

/// splitmix64: the seed mixer behind every random stream of the simulator.
inline uint64_t mix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

/// xorshift64*: a fast reproducible stream for per-pixel noise.
struct FastRandom {
  uint64_t state;
  explicit FastRandom(uint64_t seed) : state(mix64(seed) | 1) {}
  uint64_t next() {
    state ^= state >> 12;
    state ^= state << 25;
    state ^= state >> 27;
    return state * 2685821657736338717ull;
  }
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  /// Standard normal (Box-Muller), platform independent unlike std::normal_distribution.
  double normal() {
    const double u1 = 1.0 - uniform();
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
};

/// Applies the depth flaws of effects to raster (the whole image) and writes depth units
/// (1000 per metre) into depth.
void makeDepth(const SimEffects& effects, const Intrinsics& intrinsics, uint64_t frameSeed,
               uint64_t sceneSeed, double time_s, const Raster& raster,
               std::vector<uint16_t>& depth);

/// Applies gain drift, noise and the camera's gamma to raster and writes 8-bit BGR.
void makeColour(const SimEffects& effects, uint64_t frameSeed, uint64_t sceneSeed, double time_s,
                const Raster& raster, std::vector<uint8_t>& bgr);

}  // namespace armcap::hal::simdetail
