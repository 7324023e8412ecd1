// Depth lifting: marker quad + registered depth -> 3D centre (camera frame) -> body frame B.
#include <armcap/algo/depth_lifting.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace armcap::algo {

const char* toString(DepthSampling sampling) {
  switch (sampling) {
    case DepthSampling::PaperCentre3x3:
      return "paper";
    case DepthSampling::RobustPlane:
      return "plane";
    case DepthSampling::QuadMedian:
      return "median";
  }
  return "?";
}

DepthSampling depthSamplingFromString(const char* name) {
  if (std::strcmp(name, "paper") == 0) return DepthSampling::PaperCentre3x3;
  if (std::strcmp(name, "plane") == 0) return DepthSampling::RobustPlane;
  if (std::strcmp(name, "median") == 0) return DepthSampling::QuadMedian;
  throw std::invalid_argument(std::string("unknown depth sampling '") + name +
                              "' (expected paper, plane or median)");
}

Vec3 backProject(const Pixel& pixel, double z_m, const PinholeIntrinsics& k) {
  return {(pixel.u - k.cx) * z_m / k.fx, (pixel.v - k.cy) * z_m / k.fy, z_m};
}

namespace {

struct DepthSample {
  double u, v, z;
};

double median(std::vector<double> values) {
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  double m = values[mid];
  if (values.size() % 2 == 0) m = (m + *std::max_element(values.begin(), values.begin() + mid)) / 2;
  return m;
}

// z of a pixel, or 0 when it has none or it lies outside [minDepth, maxDepth].
double depthAt(const DepthView& depth, int u, int v, const DepthLiftParams& p) {
  if (u < 0 || v < 0 || u >= depth.width || v >= depth.height) return 0;
  const uint16_t d = depth.at(u, v);
  if (d == 0) return 0;
  const double z = d / depth.depthFactor;
  return (z < p.minDepth_m || z > p.maxDepth_m) ? 0 : z;
}

// Every valid depth pixel inside the quad shrunk by quadScale about its centre.
std::vector<DepthSample> samplesInQuad(const DepthView& depth, const MarkerQuad& quad,
                                       const Pixel& centre, const DepthLiftParams& p) {
  MarkerQuad q;
  for (int k = 0; k < 4; ++k)
    q[k] = {centre.u + p.quadScale * (quad[k].u - centre.u),
            centre.v + p.quadScale * (quad[k].v - centre.v)};
  double u0 = q[0].u, u1 = q[0].u, v0 = q[0].v, v1 = q[0].v;
  for (const Pixel& c : q) {
    u0 = std::min(u0, c.u);
    u1 = std::max(u1, c.u);
    v0 = std::min(v0, c.v);
    v1 = std::max(v1, c.v);
  }
  // Inside a convex quad: the same side of all four edges (either winding).
  auto inside = [&q](double u, double v) {
    int positive = 0, negative = 0;
    for (int k = 0; k < 4; ++k) {
      const Pixel& a = q[k];
      const Pixel& b = q[(k + 1) % 4];
      const double cross = (b.u - a.u) * (v - a.v) - (b.v - a.v) * (u - a.u);
      if (cross > 0) ++positive;
      if (cross < 0) ++negative;
    }
    return positive == 0 || negative == 0;
  };
  std::vector<DepthSample> samples;
  for (int v = static_cast<int>(std::ceil(v0)); v <= static_cast<int>(std::floor(v1)); ++v)
    for (int u = static_cast<int>(std::ceil(u0)); u <= static_cast<int>(std::floor(u1)); ++u) {
      if (!inside(u, v)) continue;
      const double z = depthAt(depth, u, v, p);
      if (z > 0) samples.push_back({static_cast<double>(u), static_cast<double>(v), z});
    }
  return samples;
}

// Least-squares plane in inverse depth, 1/z = a u + b v + c (a flat marker is exactly such a
// plane under a pinhole camera), over the samples flagged in use. False when degenerate.
bool fitInversePlane(const std::vector<DepthSample>& s, const std::vector<bool>& use,
                     double centreU, double centreV, double plane[3]) {
  // Normal equations in coordinates centred on the marker centre, for conditioning.
  double m[3][4] = {};
  for (size_t i = 0; i < s.size(); ++i) {
    if (!use[i]) continue;
    const double row[3] = {s[i].u - centreU, s[i].v - centreV, 1.0};
    const double w = 1.0 / s[i].z;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) m[r][c] += row[r] * row[c];
      m[r][3] += row[r] * w;
    }
  }
  for (int col = 0; col < 3; ++col) {  // Gaussian elimination with partial pivoting
    int pivot = col;
    for (int r = col + 1; r < 3; ++r)
      if (std::abs(m[r][col]) > std::abs(m[pivot][col])) pivot = r;
    if (std::abs(m[pivot][col]) < 1e-9) return false;
    for (int c = 0; c < 4; ++c) std::swap(m[col][c], m[pivot][c]);
    for (int r = 0; r < 3; ++r) {
      if (r == col) continue;
      const double f = m[r][col] / m[col][col];
      for (int c = col; c < 4; ++c) m[r][c] -= f * m[col][c];
    }
  }
  for (int r = 0; r < 3; ++r) plane[r] = m[r][3] / m[r][r];
  return true;
}

LiftedMarker liftMedian(const std::vector<DepthSample>& samples, const Pixel& centre,
                        const PinholeIntrinsics& k, const DepthLiftParams& p) {
  LiftedMarker out;
  if (samples.empty()) return out;
  std::vector<double> z;
  z.reserve(samples.size());
  for (const DepthSample& s : samples) z.push_back(s.z);
  const double zMedian = median(z);
  double sum2 = 0;
  for (double zi : z)
    if (std::abs(zi - zMedian) <= p.outlierThreshold_m) {
      sum2 += (zi - zMedian) * (zi - zMedian);
      ++out.samplesUsed;
    }
  out.residualRms_m = std::sqrt(sum2 / std::max(1, out.samplesUsed));
  out.camera_m = backProject(centre, zMedian, k);
  return out;
}

LiftedMarker liftPlane(const std::vector<DepthSample>& samples, const Pixel& centre,
                       const PinholeIntrinsics& k, const DepthLiftParams& p) {
  if (static_cast<int>(samples.size()) < std::max(3, p.minSamples))
    return liftMedian(samples, centre, k, p);
  // Start from the median to drop gross outliers (background seen through mixed pixels at
  // the arm's edge), then alternate fit and rejection about the plane.
  std::vector<double> z;
  for (const DepthSample& s : samples) z.push_back(s.z);
  const double zMedian = median(z);
  std::vector<bool> use(samples.size());
  for (size_t i = 0; i < samples.size(); ++i)
    use[i] = std::abs(samples[i].z - zMedian) <= 3 * p.outlierThreshold_m;
  double plane[3] = {0, 0, 1 / zMedian};
  std::vector<double> residual(samples.size());
  for (int iteration = 0; iteration <= p.fitIterations; ++iteration) {
    if (std::count(use.begin(), use.end(), true) < std::max(3, p.minSamples) ||
        !fitInversePlane(samples, use, centre.u, centre.v, plane))
      return liftMedian(samples, centre, k, p);
    std::vector<double> absResidual;
    for (size_t i = 0; i < samples.size(); ++i) {
      const double w =
          plane[0] * (samples[i].u - centre.u) + plane[1] * (samples[i].v - centre.v) + plane[2];
      residual[i] = w > 0 ? samples[i].z - 1 / w : 1e9;
      if (use[i]) absResidual.push_back(std::abs(residual[i]));
    }
    if (iteration == p.fitIterations) break;
    // Noise-adaptive threshold: the configured one, or 2.5 robust sigmas if the data are
    // noisier (Kinect depth noise grows with z^2).
    const double threshold = std::max(p.outlierThreshold_m, 2.5 * 1.4826 * median(absResidual));
    for (size_t i = 0; i < samples.size(); ++i) use[i] = std::abs(residual[i]) <= threshold;
  }
  LiftedMarker out;
  if (plane[2] <= 0) return liftMedian(samples, centre, k, p);
  const double zCentre = 1 / plane[2];  // the plane at the centre pixel (centred coordinates)
  if (zCentre < p.minDepth_m || zCentre > p.maxDepth_m) return liftMedian(samples, centre, k, p);
  double sum2 = 0;
  for (size_t i = 0; i < samples.size(); ++i)
    if (use[i]) {
      sum2 += residual[i] * residual[i];
      ++out.samplesUsed;
    }
  out.residualRms_m = std::sqrt(sum2 / std::max(1, out.samplesUsed));
  out.camera_m = backProject(centre, zCentre, k);
  return out;
}

}  // namespace

LiftedMarker liftMarker(const DepthView& depth, const MarkerQuad& quad,
                        const PinholeIntrinsics& intrinsics, const DepthLiftParams& p) {
  if (depth.empty() || depth.strideBytes < 2 * depth.width)
    throw std::invalid_argument("liftMarker: empty depth view or stride < 2 * width");
  if (!(depth.depthFactor > 0))
    throw std::invalid_argument("liftMarker: depthFactor must be positive");
  if (!(p.quadScale > 0 && p.quadScale <= 1.5) || !(p.outlierThreshold_m > 0))
    throw std::invalid_argument("liftMarker: need 0 < quadScale <= 1.5, outlierThreshold_m > 0");
  const Pixel centre = quadCentre(quad);
  if (p.sampling == DepthSampling::PaperCentre3x3) {
    LiftedMarker out;
    const int u = static_cast<int>(std::lround(centre.u));
    const int v = static_cast<int>(std::lround(centre.v));
    double z = depthAt(depth, u, v, p);
    out.samplesUsed = z > 0 ? 1 : 0;
    if (z <= 0) {  // the paper's hole filling: mean of the valid 3x3 neighbours
      double sum = 0;
      for (int dv = -1; dv <= 1; ++dv)
        for (int du = -1; du <= 1; ++du) {
          const double zi = depthAt(depth, u + du, v + dv, p);
          if (zi > 0) {
            sum += zi;
            ++out.samplesUsed;
          }
        }
      if (out.samplesUsed > 0) z = sum / out.samplesUsed;
    }
    if (z > 0) {
      out.camera_m = backProject(centre, z, intrinsics);
      out.residualRms_m = 0;
    }
    return out;
  }
  const std::vector<DepthSample> samples = samplesInQuad(depth, quad, centre, p);
  return p.sampling == DepthSampling::RobustPlane ? liftPlane(samples, centre, intrinsics, p)
                                                  : liftMedian(samples, centre, intrinsics, p);
}

Mat3 defaultBodyFromCamera(Side side) {
  if (side == Side::Right) return {1, 0, 0, 0, -1, 0, 0, 0, -1};
  return {-1, 0, 0, 0, -1, 0, 0, 0, 1};
}

Vec3 rotate(const Mat3& r, const Vec3& p) {
  if (isMissing(p)) return kMissingVec3;
  return {r[0] * p.x + r[1] * p.y + r[2] * p.z, r[3] * p.x + r[4] * p.y + r[5] * p.z,
          r[6] * p.x + r[7] * p.y + r[8] * p.z};
}

std::array<Vec3, 3> toBodyRelativeToShoulder(const Mat3& bodyFromCamera,
                                             const std::array<Vec3, 3>& camera_m) {
  std::array<Vec3, 3> out{kMissingVec3, kMissingVec3, kMissingVec3};
  if (isMissing(camera_m[0])) return out;
  const Vec3 shoulder = rotate(bodyFromCamera, camera_m[0]);
  for (int i = 0; i < 3; ++i) {
    if (isMissing(camera_m[i])) continue;
    const Vec3 p = rotate(bodyFromCamera, camera_m[i]);
    out[i] = {p.x - shoulder.x, p.y - shoulder.y, p.z - shoulder.z};
  }
  return out;
}

}  // namespace armcap::algo
