// The still scene's reference file and frames as depth grids, for "camera moved".
#include <armcap/daemon/camera_check.h>

#include <armcap/daemon/mounting.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace armcap::daemon {

namespace {

nlohmann::json numberOrNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nullptr; }

nlohmann::json gravityJson(const std::optional<GravityMeasurement>& gravity) {
  if (!gravity) return nullptr;
  const algo::GravityEstimate& e = gravity->estimate;
  return {{"source", gravity->source},
          {"status", algo::toString(e.status)},
          {"down", {e.down.x, e.down.y, e.down.z}},
          {"tilt_deg", numberOrNull(e.tilt_deg)},
          {"roll_deg", numberOrNull(e.roll_deg)},
          {"tilt_uncertainty_deg", numberOrNull(e.tiltUncertainty_deg)},
          {"roll_uncertainty_deg", numberOrNull(e.rollUncertainty_deg)}};
}

double numberAt(const nlohmann::json& j, const char* key) {
  const nlohmann::json& v = j.at(key);
  return v.is_number() ? v.get<double>() : algo::kNaN;
}

std::optional<GravityMeasurement> gravityFromJson(const nlohmann::json& j) {
  if (j.is_null()) return std::nullopt;
  GravityMeasurement m;
  m.source = j.at("source").get<std::string>();
  algo::GravityEstimate& e = m.estimate;
  const std::string status = j.at("status").get<std::string>();
  bool known = false;
  for (algo::GravityStatus s : {algo::GravityStatus::Found, algo::GravityStatus::TiltOnly,
                                algo::GravityStatus::RollOnly, algo::GravityStatus::NotFound})
    if (status == algo::toString(s)) {
      e.status = s;
      known = true;
    }
  if (!known) throw std::runtime_error("unknown gravity status \"" + status + "\"");
  const nlohmann::json& d = j.at("down");
  if (!d.is_array() || d.size() != 3) throw std::runtime_error("gravity down must be 3 numbers");
  e.down = {d[0].get<double>(), d[1].get<double>(), d[2].get<double>()};
  e.tilt_deg = numberAt(j, "tilt_deg");
  e.roll_deg = numberAt(j, "roll_deg");
  e.tiltUncertainty_deg = numberAt(j, "tilt_uncertainty_deg");
  e.rollUncertainty_deg = numberAt(j, "roll_uncertainty_deg");
  return m;
}

}  // namespace

GravityChange compareGravity(const GravityMeasurement& reference, const GravityMeasurement& now) {
  GravityChange c;
  const algo::GravityEstimate& r = reference.estimate;
  const algo::GravityEstimate& n = now.estimate;
  if (!n.found()) {
    c.reason = "gravity not measured now: " + n.reason;
    return c;
  }
  if (reference.source != now.source) {
    c.reason = "gravity now from " + now.source + ", at calibration from " + reference.source +
               ": not compared";
    return c;
  }
  const double limit = kGravityCompareUncertainty_deg;
  double sum2 = 0;
  if (r.tiltMeasured() && n.tiltMeasured() && r.tiltUncertainty_deg <= limit &&
      n.tiltUncertainty_deg <= limit) {
    c.tilt_deg = n.tilt_deg - r.tilt_deg;
    sum2 += c.tilt_deg * c.tilt_deg;
    c.measured = true;
  }
  if (r.rollMeasured() && n.rollMeasured() && r.rollUncertainty_deg <= limit &&
      n.rollUncertainty_deg <= limit) {
    c.roll_deg = n.roll_deg - r.roll_deg;
    sum2 += c.roll_deg * c.roll_deg;
    c.measured = true;
  }
  char text[200];
  if (!c.measured) {
    std::snprintf(text, sizeof text, "%s: no axis measured within %.1f deg both times",
                  now.source.c_str(), limit);
  } else {
    c.angle_deg = std::sqrt(sum2);
    std::snprintf(text, sizeof text, "%s turned %.2f deg (tilt %+.2f, roll %+.2f deg)",
                  now.source.c_str(), c.angle_deg, c.tilt_deg, c.roll_deg);
  }
  c.reason = text;
  return c;
}

void writeSceneReference(const std::string& path, const SceneReference& r) {
  const algo::DepthGrid& g = r.depth;
  std::vector<int> millimetres;
  millimetres.reserve(g.depth_m.size());
  for (float z : g.depth_m)
    millimetres.push_back(std::isfinite(z) ? static_cast<int>(std::lround(1e3 * z)) : 0);
  const nlohmann::json j = {{"format", "armcap-scene-reference"},
                            {"version", 1},
                            {"measured_at", r.measuredAt},
                            {"frames", r.frames},
                            {"width", g.width},
                            {"height", g.height},
                            {"step_px", g.step_px},
                            {"fx", g.intrinsics.fx},
                            {"fy", g.intrinsics.fy},
                            {"cx", g.intrinsics.cx},
                            {"cy", g.intrinsics.cy},
                            {"depth_mm", millimetres},
                            {"gravity", gravityJson(r.gravity)}};
  writeFileAtomically(path, j.dump() + "\n", "scene reference");
}

SceneReference readSceneReference(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read the scene reference");
  std::stringstream text;
  text << in.rdbuf();
  const nlohmann::json j = nlohmann::json::parse(text.str(), nullptr, false);
  if (!j.is_object() || j.value("format", "") != "armcap-scene-reference")
    throw std::runtime_error(path + ": not an armcap scene reference");
  if (j.value("version", 0) != 1) throw std::runtime_error(path + ": unsupported version");
  SceneReference r;
  algo::DepthGrid& g = r.depth;
  try {
    r.measuredAt = j.value("measured_at", "");
    r.frames = j.value("frames", 0);
    g.width = j.at("width").get<int>();
    g.height = j.at("height").get<int>();
    g.step_px = j.at("step_px").get<int>();
    g.intrinsics = {j.at("fx").get<double>(), j.at("fy").get<double>(), j.at("cx").get<double>(),
                    j.at("cy").get<double>()};
    const nlohmann::json& d = j.at("depth_mm");
    // A reference of gravity alone (a capture without depth): no grid at all.
    const bool noDepth = r.frames == 0 && g.width == 0 && g.height == 0 && d.is_array() && d.empty();
    if (!noDepth && (g.width <= 0 || g.height <= 0 || g.width > 4096 || g.height > 4096 || g.step_px < 1 ||
        !(g.intrinsics.fx > 0) || !(g.intrinsics.fy > 0) || !d.is_array() ||
        d.size() != static_cast<size_t>(g.width) * g.height))
      throw std::runtime_error("inconsistent sizes");
    g.depth_m.reserve(d.size());
    for (const nlohmann::json& v : d) {
      const int mm = v.get<int>();
      if (mm < 0) throw std::runtime_error("negative depth");
      g.depth_m.push_back(mm == 0 ? std::nanf("") : static_cast<float>(1e-3 * mm));
    }
    if (const auto it = j.find("gravity"); it != j.end()) r.gravity = gravityFromJson(*it);
    if (noDepth && !r.gravity) throw std::runtime_error("neither depth nor gravity");
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": not a valid scene reference (" + e.what() + ")");
  }
  return r;
}

algo::DepthGrid frameDepthGrid(const hal::Frame& frame, const hal::CameraInfo& camera) {
  const hal::Intrinsics& k = camera.intrinsics;
  const size_t pixels = static_cast<size_t>(k.width) * k.height;
  if (!frame.hasDepth() || frame.width != k.width || frame.height != k.height ||
      frame.depth.size() != pixels || !(frame.depthFactor > 0) || !(k.fx > 0) || !(k.fy > 0))
    return {};
  return algo::depthGrid(
      {frame.width, frame.height, 2 * frame.width, frame.depth.data(), frame.depthFactor},
      {k.fx, k.fy, k.cx, k.cy});
}

}  // namespace armcap::daemon
