// The IK problem's terms: cost (1), occlusion cost (3), pins (4a,b), regularity, torque (2b).
#include "ik_problem.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace armcap::algo {
namespace ik_detail {
namespace {

Vec3 sub(const Vec3& a, const Vec3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
double norm(const Vec3& v) { return std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z); }
bool finite(double v) { return std::isfinite(v); }

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("solveIk: " + what);
}

void validateSettings(const IkSettings& s) {
  require(
      finite(s.lengths.upperArm_m) && s.lengths.upperArm_m > 0 && finite(s.lengths.forearm_m) &&
          s.lengths.forearm_m > 0,
      "segment lengths must be positive metres (got l1 = " + std::to_string(s.lengths.upperArm_m) +
          ", l2 = " + std::to_string(s.lengths.forearm_m) + ")");
  for (int i = 0; i < 4; ++i)
    require(finite(s.minAngle_rad[i]) && finite(s.maxAngle_rad[i]) &&
                s.minAngle_rad[i] < s.maxAngle_rad[i],
            "joint range " + std::to_string(i + 1) + " must have min < max (constraint 2a)");
  require(finite(s.maxJointVelocity_radps) && s.maxJointVelocity_radps > 0,
          "maxJointVelocity_radps must be positive (constraint 2c)");
  require(finite(s.maxJointTorque_Nm) && s.maxJointTorque_Nm > 0,
          "maxJointTorque_Nm must be positive (constraint 2b)");
  require(s.smoothnessWeight >= 0 && s.occlusionPostureWeight >= 0 && s.occlusionPinWeight >= 0 &&
              finite(s.smoothnessWeight) && finite(s.occlusionPostureWeight) &&
              finite(s.occlusionPinWeight),
          "weights must be finite and non-negative");
  require(finite(s.occlusionSwivelRadius_m) && s.occlusionSwivelRadius_m >= 0,
          "occlusionSwivelRadius_m must be finite and non-negative");
  require(finite(s.referenceRate_Hz) && s.referenceRate_Hz > 0, "referenceRate_Hz must be > 0");
  require(s.minMarkerRange_m > 0, "minMarkerRange_m must be > 0");
  require(s.refinementWindowSamples >= 1 && s.maxSweeps >= 0 && s.maxIterationsPerSample >= 1 &&
              s.maxIterationsPerWindow >= 1,
          "solver counts must be positive");
}

// ΔM of cost (1). The paper writes max(Mk) − min(Mk) of a 3D marker, which is ambiguous;
// we read it as the length of the per-axis range vector (the diagonal of the trajectory's
// bounding box): one scalar per marker, so the cost stays a sum of squared distances and an
// axis along which the marker hardly moves cannot blow the weight up.
double markerRange(const std::vector<Vec3>& rel, double floor_m) {
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  bool any = false;
  for (const Vec3& v : rel) {
    if (isMissing(v)) continue;
    any = true;
    lo = {std::min(lo.x, v.x), std::min(lo.y, v.y), std::min(lo.z, v.z)};
    hi = {std::max(hi.x, v.x), std::max(hi.y, v.y), std::max(hi.z, v.z)};
  }
  return any ? std::max(norm(sub(hi, lo)), floor_m) : floor_m;
}

// Runs of samples where `missing` holds, as occlusion segments.
void addRuns(const std::vector<char>& missing, IkOcclusion::Marker marker,
             std::vector<IkOcclusion>& out) {
  const std::size_t n = missing.size();
  for (std::size_t t = 0; t < n;) {
    if (!missing[t]) {
      ++t;
      continue;
    }
    std::size_t end = t;
    while (end < n && missing[end]) ++end;
    out.push_back({marker, t, end - t});
    t = end;
  }
}

}  // namespace

double Problem::smoothWeight(std::size_t t) const {
  if (t == 0 || !solvable[t] || !solvable[t - 1]) return 0.0;
  const double ratio = 1.0 / (settings.referenceRate_Hz * (time_s[t] - time_s[t - 1]));
  // (dt_ref / dt)²: the same angular velocity costs the same at any sampling rate.
  return settings.smoothnessWeight * ratio * ratio;
}

Problem prepareProblem(const IkInput& in, const IkSettings& settings) {
  validateSettings(settings);
  const std::size_t n = in.time_s.size();
  require(in.shoulder_m.size() == n && in.elbow_m.size() == n && in.hand_m.size() == n,
          "time_s, shoulder_m, elbow_m and hand_m must have the same length (" + std::to_string(n) +
              ", " + std::to_string(in.shoulder_m.size()) + ", " +
              std::to_string(in.elbow_m.size()) + ", " + std::to_string(in.hand_m.size()) + ")");
  auto noInfinity = [](const Vec3& v) {
    return !(std::isinf(v.x) || std::isinf(v.y) || std::isinf(v.z));
  };
  for (std::size_t t = 0; t < n; ++t) {
    require(finite(in.time_s[t]), "time_s[" + std::to_string(t) + "] is not finite");
    require(noInfinity(in.shoulder_m[t]) && noInfinity(in.elbow_m[t]) && noInfinity(in.hand_m[t]),
            "a marker position at sample " + std::to_string(t) +
                " is infinite (missing markers are NaN)");
    require(t == 0 || in.time_s[t] > in.time_s[t - 1],
            "time_s must increase strictly (sample " + std::to_string(t) + ")");
  }

  Problem p;
  p.settings = settings;
  p.inertia = armInertiaFromAnthropometry(settings.body, settings.lengths);
  p.n = n;
  p.time_s = in.time_s;
  p.flags.assign(n, 0);
  p.solvable.assign(n, 0);
  p.elbowRel_m.assign(n, kMissingVec3);
  p.handRel_m.assign(n, kMissingVec3);
  p.postureRef.assign(n, JointAngles{});
  p.hasRef.assign(n, 0);
  p.swivelRef_rad.assign(n, kNaN);
  p.pinsOf.assign(n, {});
  p.velocityLimit_radps = settings.maxJointVelocity_radps;
  for (int i = 0; i < 4; ++i) p.range_rad[i] = settings.maxAngle_rad[i] - settings.minAngle_rad[i];

  // A missing shoulder marker is bridged by linear interpolation between the nearest known
  // samples (held constant before the first / after the last): the thorax moves little and
  // slowly compared with the arm, and every other term is relative to it.
  std::vector<Vec3> shoulder = in.shoulder_m;
  std::vector<char> shoulderMissing(n, 0), elbowMissing(n, 0), handMissing(n, 0);
  std::size_t previousKnown = kNone;
  for (std::size_t t = 0; t < n; ++t) {
    if (!isMissing(shoulder[t])) {
      previousKnown = t;
      continue;
    }
    shoulderMissing[t] = 1;
    std::size_t next = t + 1;
    while (next < n && isMissing(in.shoulder_m[next])) ++next;
    if (previousKnown == kNone && next == n) continue;  // never seen: nothing to bridge with
    if (previousKnown == kNone) {
      shoulder[t] = in.shoulder_m[next];
    } else if (next == n) {
      shoulder[t] = in.shoulder_m[previousKnown];
    } else {
      const Vec3& a = in.shoulder_m[previousKnown];
      const Vec3& b = in.shoulder_m[next];
      const double u =
          (in.time_s[t] - in.time_s[previousKnown]) / (in.time_s[next] - in.time_s[previousKnown]);
      shoulder[t] = {a.x + u * (b.x - a.x), a.y + u * (b.y - a.y), a.z + u * (b.z - a.z)};
    }
    p.flags[t] |= kShoulderBridged;
  }

  for (std::size_t t = 0; t < n; ++t) {
    const bool haveShoulder = !isMissing(shoulder[t]);
    elbowMissing[t] = isMissing(in.elbow_m[t]) ? 1 : 0;
    handMissing[t] = isMissing(in.hand_m[t]) ? 1 : 0;
    if (haveShoulder && !elbowMissing[t]) p.elbowRel_m[t] = sub(in.elbow_m[t], shoulder[t]);
    if (haveShoulder && !handMissing[t]) p.handRel_m[t] = sub(in.hand_m[t], shoulder[t]);
    if (elbowMissing[t]) p.flags[t] |= kElbowMissing;
    if (handMissing[t]) p.flags[t] |= kHandMissing;
    p.solvable[t] = haveShoulder && (!elbowMissing[t] || !handMissing[t]);
    if (!p.solvable[t]) p.flags[t] |= kNotEstimated;
  }

  // Cost (1): α = 1/l1, β = 1/(l1 + l2), each divided by its marker's ΔM.
  p.elbowRange_m = markerRange(p.elbowRel_m, settings.minMarkerRange_m);
  p.handRange_m = markerRange(p.handRel_m, settings.minMarkerRange_m);
  p.elbowWeight = 1.0 / settings.lengths.upperArm_m / p.elbowRange_m;
  p.handWeight = 1.0 / (settings.lengths.upperArm_m + settings.lengths.forearm_m) / p.handRange_m;

  // The swivels seen, for the hidden-elbow reference (swivelSeenNear).
  if (settings.occlusionSwivelRadius_m > 0) {
    std::vector<std::size_t> seen;
    for (std::size_t t = 0; t < n; ++t)
      if (!isMissing(p.elbowRel_m[t]) && !isMissing(p.handRel_m[t])) seen.push_back(t);
    std::sort(seen.begin(), seen.end(), [&](std::size_t a, std::size_t b) {
      return p.handRel_m[a].x < p.handRel_m[b].x;
    });
    for (std::size_t t : seen) {
      p.seenHand_m.push_back(p.handRel_m[t]);
      p.seenSwivel_rad.push_back(swivelAngle(p.elbowRel_m[t], p.handRel_m[t]));
    }
  }
  p.nearSwivel_rad.assign(n, kNaN);
  p.nearWeight.assign(n, -1.0);

  addRuns(shoulderMissing, IkOcclusion::Marker::Shoulder, p.occlusions);
  addRuns(elbowMissing, IkOcclusion::Marker::Elbow, p.occlusions);
  addRuns(handMissing, IkOcclusion::Marker::Hand, p.occlusions);

  // Pins (4a, 4b): the occluded marker's model position at the first (last) occluded sample
  // equals the one computed at the sample just before (after), where that marker was seen.
  for (const IkOcclusion& oc : p.occlusions) {
    if (oc.marker == IkOcclusion::Marker::Shoulder) continue;
    const bool hand = oc.marker == IkOcclusion::Marker::Hand;
    const std::vector<char>& missing = hand ? handMissing : elbowMissing;
    const std::size_t first = oc.first, last = oc.first + oc.count - 1;
    auto addPin = [&](std::size_t pinned, std::size_t source) {
      if (!p.solvable[pinned] || !p.solvable[source] || missing[source]) return;
      p.pinsOf[pinned].push_back(p.pins.size());
      p.pinsOf[source].push_back(p.pins.size());
      p.pins.push_back({pinned, source, hand});
      p.flags[pinned] |= kOcclusionPinned;
    };
    if (first > 0) addPin(first, first - 1);
    if (last + 1 < n) addPin(last, last + 1);
  }
  return p;
}

void updatePostureReferences(Problem& p, const std::vector<JointAngles>& theta) {
  auto known = [&](std::size_t t) { return p.solvable[t] && std::isfinite(theta[t][0]); };
  for (const IkOcclusion& oc : p.occlusions) {
    if (oc.marker == IkOcclusion::Marker::Shoulder) continue;
    const std::size_t before = oc.first > 0 && known(oc.first - 1) ? oc.first - 1 : kNone;
    const std::size_t after =
        oc.first + oc.count < p.n && known(oc.first + oc.count) ? oc.first + oc.count : kNone;
    for (std::size_t t = oc.first; t < oc.first + oc.count; ++t) {
      if (!p.solvable[t]) continue;
      if (before == kNone && after == kNone) {
        p.hasRef[t] = 0;
        continue;
      }
      // θ_oc of cost (3) is the last estimate before the occlusion; where the occlusion also
      // has an end we blend towards the first estimate after it, consistent with pin (4b).
      double u = 0.0;
      if (before == kNone)
        u = 1.0;
      else if (after != kNone)
        u = (p.time_s[t] - p.time_s[before]) / (p.time_s[after] - p.time_s[before]);
      const JointAngles& a = theta[before == kNone ? after : before];
      const JointAngles& b = theta[after == kNone ? before : after];
      for (int i = 0; i < 4; ++i) p.postureRef[t][i] = a[i] + u * (b[i] - a[i]);
      p.hasRef[t] = 1;
      if (oc.marker == IkOcclusion::Marker::Elbow && !isMissing(p.handRel_m[t])) {
        // The elbow's swivel about the shoulder→hand axis, blended between its values at the
        // two ends, defines where the unseen elbow should be for the seen hand...
        const ArmPoints pa = forwardKinematics(a, p.settings.lengths, p.settings.side);
        const ArmPoints pb = forwardKinematics(b, p.settings.lengths, p.settings.side);
        const double sa = swivelAngle(pa.elbow, pa.hand);
        const double d = std::remainder(swivelAngle(pb.elbow, pb.hand) - sa, 2 * kPi);
        p.swivelRef_rad[t] = sa + u * d;
        // ...plus how the swivel seen with the hand near here departs from the same blend
        // of the swivels seen near the two ends (0 at the ends: the pins still hold), in
        // proportion to how much was seen near here and near the ends.
        const std::size_t ea = before == kNone ? after : before;
        const std::size_t eb = after == kNone ? before : after;
        double wt = 0, wa = 0, wb = 0;
        const double st = swivelSeenNear(p, t, wt);
        const double na = swivelSeenNear(p, ea, wa);
        const double nb = swivelSeenNear(p, eb, wb);
        if (wt > 0 && wa > 0 && wb > 0) {
          const double blendSeen = na + u * std::remainder(nb - na, 2 * kPi);
          const double trust = wt / (wt + 1) * std::min(wa, wb) / (std::min(wa, wb) + 1);
          p.swivelRef_rad[t] += trust * std::remainder(st - blendSeen, 2 * kPi);
        }
      }
    }
  }
}

double markerTerm(const Problem& p, std::size_t t, const JointAngles& theta, double* grad) {
  ArmJacobians jac;
  const ArmPoints pts = forwardKinematics(theta, p.settings.lengths, p.settings.side, jac);
  double cost = 0.0;
  auto add = [&](const Vec3& measured, const Vec3& model, const std::array<double, 12>& j,
                 double weight) {
    if (isMissing(measured)) return;
    const Vec3 e = sub(measured, model);
    cost += weight * (e.x * e.x + e.y * e.y + e.z * e.z);
    if (!grad) return;
    for (int k = 0; k < 4; ++k)
      grad[k] -= 2.0 * weight * (e.x * j[k] + e.y * j[4 + k] + e.z * j[8 + k]);
  };
  add(p.elbowRel_m[t], pts.elbow, jac.elbow, p.elbowWeight);
  add(p.handRel_m[t], pts.hand, jac.hand, p.handWeight);
  return cost;
}

namespace {
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
Vec3 scaled(const Vec3& v, double s) { return {v.x * s, v.y * s, v.z * s}; }

// Unit axis n (shoulder→hand) and the circle's "elbow down" and second directions.
void swivelFrame(const Vec3& handRel, Vec3& n, Vec3& down, Vec3& side) {
  const double h = norm(handRel);
  n = h > 1e-9 ? scaled(handRel, 1.0 / h) : Vec3{0, -1, 0};
  Vec3 g{0, -1, 0};
  if (std::fabs(dot(g, n)) > 0.999) g = {1, 0, 0};  // hand straight down or up
  down = sub(g, scaled(n, dot(g, n)));
  down = scaled(down, 1.0 / norm(down));
  side = cross(n, down);
}
}  // namespace

double swivelAngle(const Vec3& elbowRel, const Vec3& handRel) {
  Vec3 n, down, side;
  swivelFrame(handRel, n, down, side);
  const Vec3 r = sub(elbowRel, scaled(n, dot(elbowRel, n)));
  return std::atan2(dot(r, side), dot(r, down));
}

double swivelSeenNear(Problem& p, std::size_t t, double& weight) {
  if (p.nearWeight[t] >= 0) {
    weight = p.nearWeight[t];
    return p.nearSwivel_rad[t];
  }
  const double sigma = p.settings.occlusionSwivelRadius_m;
  const Vec3& hand = p.handRel_m[t];
  double sumCos = 0, sumSin = 0, sum = 0;
  if (sigma > 0 && !isMissing(hand)) {
    const double reach = 3 * sigma;
    auto it = std::lower_bound(p.seenHand_m.begin(), p.seenHand_m.end(), hand.x - reach,
                               [](const Vec3& v, double x) { return v.x < x; });
    for (; it != p.seenHand_m.end() && it->x <= hand.x + reach; ++it) {
      const Vec3 d = sub(*it, hand);
      const double d2 = d.x * d.x + d.y * d.y + d.z * d.z;
      if (d2 > reach * reach) continue;
      // Gaussian, lowered to reach 0 at the cut-off: a hand a rounding error from it
      // changes nothing.
      const double w = std::exp(-0.5 * d2 / (sigma * sigma)) - std::exp(-4.5);
      if (w <= 0) continue;
      const double swivel = p.seenSwivel_rad[static_cast<std::size_t>(it - p.seenHand_m.begin())];
      sumCos += w * std::cos(swivel);
      sumSin += w * std::sin(swivel);
      sum += w;
    }
  }
  p.nearWeight[t] = weight = sum;
  p.nearSwivel_rad[t] = sum > 0 ? std::atan2(sumSin, sumCos) : kNaN;
  return p.nearSwivel_rad[t];
}

Vec3 elbowAtSwivel(const Problem& p, const Vec3& handRel, double swivel) {
  const double l1 = p.settings.lengths.upperArm_m, l2 = p.settings.lengths.forearm_m;
  Vec3 n, down, side;
  swivelFrame(handRel, n, down, side);
  const double d = std::clamp(norm(handRel), std::fabs(l1 - l2) + 1e-6, l1 + l2 - 1e-6);
  const double along = (l1 * l1 - l2 * l2 + d * d) / (2 * d);
  const double radius = std::sqrt(std::max(0.0, l1 * l1 - along * along));
  const double c = radius * std::cos(swivel), s = radius * std::sin(swivel);
  return {along * n.x + c * down.x + s * side.x, along * n.y + c * down.y + s * side.y,
          along * n.z + c * down.z + s * side.z};
}

double postureTerm(const Problem& p, std::size_t t, const JointAngles& theta, double* grad) {
  if (!p.hasRef[t]) return 0.0;
  // Cost (3) divides by θ_oc itself, which is undefined at 0 rad and not a squared norm;
  // we use the squared deviation normalised by each joint's range instead.
  double cost = 0.0;
  for (int i = 0; i < 4; ++i) {
    const double d = (theta[i] - p.postureRef[t][i]) / p.range_rad[i];
    cost += p.settings.occlusionPostureWeight * d * d;
    if (grad) grad[i] += 2.0 * p.settings.occlusionPostureWeight * d / p.range_rad[i];
  }
  // With the hand seen and the elbow not, one degree of freedom is left: the elbow's swivel
  // about the shoulder→hand axis. Blending the joint angles (above) does not keep the
  // swivel, which people keep nearly constant in reaching, so the reference elbow point of
  // the blended swivel is tracked as a soft virtual marker.
  if (std::isfinite(p.swivelRef_rad[t])) {
    const Vec3 target = elbowAtSwivel(p, p.handRel_m[t], p.swivelRef_rad[t]);
    ArmJacobians jac;
    const ArmPoints pts = forwardKinematics(theta, p.settings.lengths, p.settings.side, jac);
    const double w = p.settings.occlusionSwivelWeight /
                     (p.settings.lengths.upperArm_m * p.settings.lengths.upperArm_m);
    const Vec3 e = sub(pts.elbow, target);
    cost += w * dot(e, e);
    if (grad)
      for (int k = 0; k < 4; ++k)
        grad[k] += 2 * w * (e.x * jac.elbow[k] + e.y * jac.elbow[4 + k] + e.z * jac.elbow[8 + k]);
  }
  return cost;
}

Vec3 pinPoint(const Problem& p, const Pin& pin, const JointAngles& theta,
              std::array<double, 12>* jacobian) {
  ArmJacobians jac;
  const ArmPoints pts = forwardKinematics(theta, p.settings.lengths, p.settings.side, jac);
  if (jacobian) *jacobian = pin.hand ? jac.hand : jac.elbow;
  return pin.hand ? pts.hand : pts.elbow;
}

double pinTerm(const Problem& p, const Pin& pin, const JointAngles& theta, const Vec3& target,
               double* grad) {
  // Pins (4a, 4b) as a stiff penalty rather than equalities: three equalities on a point
  // that is at a fixed distance l from the shoulder are rank-deficient for SQP.
  const double l = pin.hand ? p.settings.lengths.upperArm_m + p.settings.lengths.forearm_m
                            : p.settings.lengths.upperArm_m;
  const double w = p.settings.occlusionPinWeight / (l * l);
  std::array<double, 12> j;
  const Vec3 e = sub(pinPoint(p, pin, theta, grad ? &j : nullptr), target);
  if (grad)
    for (int k = 0; k < 4; ++k) grad[k] += 2.0 * w * (e.x * j[k] + e.y * j[4 + k] + e.z * j[8 + k]);
  return w * (e.x * e.x + e.y * e.y + e.z * e.z);
}

void collectPinTargets(const Problem& p, const std::vector<JointAngles>& theta, std::size_t first,
                       std::size_t last, bool sourcesAfter, std::vector<PinTarget>& out) {
  auto add = [&](const Pin& pin) {
    if (pin.pinned < first || pin.pinned >= last) return;
    if (!p.solvable[pin.pinned] || !p.solvable[pin.source]) return;
    if (!std::isfinite(theta[pin.source][0]) || (!sourcesAfter && pin.source >= last)) return;
    out.push_back({&pin, pinPoint(p, pin, theta[pin.source], nullptr)});
  };
  if (last - first == 1) {  // pinsOf lists a sample's pins in the order of p.pins
    for (std::size_t k : p.pinsOf[first]) add(p.pins[k]);
  } else {
    for (const Pin& pin : p.pins) add(pin);
  }
}

double sampleObjective(const Problem& p, const std::vector<JointAngles>& theta, std::size_t t,
                       bool previous, bool next, const PinTarget* pins, std::size_t pinCount,
                       const double* x, double* grad) {
  const JointAngles th{x[0], x[1], x[2], x[3]};
  double g[4] = {0, 0, 0, 0};
  double* gp = grad ? g : nullptr;
  double cost = 0.0;
  cost += markerTerm(p, t, th, gp);
  cost += postureTerm(p, t, th, gp);
  const double wPrev = previous && t > 0 ? p.smoothWeight(t) : 0.0;
  const double wNext = next && t + 1 < p.n ? p.smoothWeight(t + 1) : 0.0;
  for (int i = 0; i < 4; ++i) {
    if (wPrev > 0) cost += smoothTerm(wPrev, theta[t - 1][i], x[i], nullptr, gp ? gp + i : nullptr);
    if (wNext > 0) cost += smoothTerm(wNext, x[i], theta[t + 1][i], gp ? gp + i : nullptr, nullptr);
  }
  for (std::size_t k = 0; k < pinCount; ++k)
    cost += pinTerm(p, *pins[k].pin, th, pins[k].point, gp);
  if (grad) std::copy(g, g + 4, grad);
  return cost;
}

ObjectiveParts objectiveTerms(const Problem& p, const std::vector<JointAngles>& theta,
                              std::size_t first, std::size_t last, const PinTarget* pins,
                              std::size_t pinCount, const double* x, double* grad) {
  auto angles = [&](std::size_t t) -> JointAngles {
    if (!x || t < first || t >= last) return theta[t];
    const double* v = x + 4 * (t - first);
    return {v[0], v[1], v[2], v[3]};
  };
  auto gradOf = [&](std::size_t t) -> double* {
    return grad && t >= first && t < last ? grad + 4 * (t - first) : nullptr;
  };
  if (grad) std::fill(grad, grad + 4 * (last - first), 0.0);
  ObjectiveParts parts;
  auto add = [&parts](double& part, double value) {
    part += value;
    parts.sum += value;
  };
  for (std::size_t t = first; t < last; ++t) {
    if (!p.solvable[t]) continue;
    const JointAngles th = angles(t);
    add(parts.marker, markerTerm(p, t, th, gradOf(t)));
    add(parts.posture, postureTerm(p, t, th, gradOf(t)));
  }
  // Pair t couples t − 1 and t.
  for (std::size_t t = std::max<std::size_t>(first, 1); t <= last && t < p.n; ++t) {
    const double w = p.smoothWeight(t);
    if (w <= 0) continue;  // an unsolvable neighbour's θ may be NaN
    const JointAngles before = angles(t - 1), at = angles(t);
    double* gBefore = gradOf(t - 1);
    double* gAt = gradOf(t);
    for (int i = 0; i < 4; ++i)
      add(parts.smooth, smoothTerm(w, before[i], at[i], gBefore ? gBefore + i : nullptr,
                                   gAt ? gAt + i : nullptr));
  }
  for (std::size_t k = 0; k < pinCount; ++k) {
    const std::size_t t = pins[k].pin->pinned;
    add(parts.pin, pinTerm(p, *pins[k].pin, angles(t), pins[k].point, gradOf(t)));
  }
  return parts;
}

ObjectiveParts objective(const Problem& p, const std::vector<JointAngles>& theta) {
  std::vector<PinTarget> pins;
  collectPinTargets(p, theta, 0, p.n, true, pins);
  return objectiveTerms(p, theta, 0, p.n, pins.data(), pins.size(), nullptr, nullptr);
}

void finiteDifferences(const Problem& p, const std::vector<JointAngles>& theta, std::size_t t,
                       JointAngles& qd, JointAngles& qdd) {
  const double ha = p.time_s[t] - p.time_s[t - 1], hb = p.time_s[t + 1] - p.time_s[t];
  for (int i = 0; i < 4; ++i) {
    const double back = (theta[t][i] - theta[t - 1][i]) / ha;
    const double fwd = (theta[t + 1][i] - theta[t][i]) / hb;
    qd[i] = (theta[t + 1][i] - theta[t - 1][i]) / (ha + hb);
    qdd[i] = 2.0 * (fwd - back) / (ha + hb);
  }
}

JointAngles torqueAt(const Problem& p, const std::vector<JointAngles>& theta, std::size_t t) {
  JointAngles qd{}, qdd{};
  finiteDifferences(p, theta, t, qd, qdd);
  return inverseDynamics(p.inertia, theta[t], qd, qdd, p.settings.side);
}

JointAngles analyticSeed(const Problem& p, std::size_t t, const JointAngles* previous) {
  if (previous) return *previous;
  const double l1 = p.settings.lengths.upperArm_m, l2 = p.settings.lengths.forearm_m;
  Vec3 elbow = p.elbowRel_m[t], hand = p.handRel_m[t];
  if (isMissing(elbow)) {
    // Hand only: put the elbow where the law of cosines allows, in the shoulder→hand plane
    // with the vertical; the solver then moves it along the swivel circle.
    const double d = std::clamp(norm(hand), std::fabs(l1 - l2) + 1e-6, l1 + l2 - 1e-6);
    const double along = (l1 * l1 - l2 * l2 + d * d) / (2 * d);
    const double out = std::sqrt(std::max(0.0, l1 * l1 - along * along));
    const Vec3 u{hand.x / d, hand.y / d, hand.z / d};
    Vec3 perp{-u.x * u.y, 1.0 - u.y * u.y, -u.z * u.y};  // vertical minus its u component
    const double pn = norm(perp) > 1e-9 ? norm(perp) : 1.0;
    elbow = {along * u.x - out * perp.x / pn, along * u.y - out * perp.y / pn,
             along * u.z - out * perp.z / pn};
  }
  if (isMissing(hand)) {
    const double ln = norm(elbow) > 1e-9 ? norm(elbow) : 1.0;
    hand = {elbow.x * (1 + l2 / ln), elbow.y * (1 + l2 / ln), elbow.z * (1 + l2 / ln)};
    JointAngles seed = analyticInverse(elbow, hand, p.settings);
    seed[3] = std::clamp(deg2rad(30), p.settings.minAngle_rad[3], p.settings.maxAngle_rad[3]);
    return seed;
  }
  return analyticInverse(elbow, hand, p.settings);
}

}  // namespace ik_detail

const char* toString(IkStatus status) {
  switch (status) {
    case IkStatus::Converged:
      return "converged";
    case IkStatus::ConvergedRoundoff:
      return "converged_roundoff";
    case IkStatus::MaxIterations:
      return "max_iterations";
    case IkStatus::Infeasible:
      return "infeasible";
    case IkStatus::Failed:
      return "failed";
    case IkStatus::NotSolved:
      return "not_solved";
  }
  return "unknown";
}

const char* toString(IkVelocityLimitReason reason) {
  switch (reason) {
    case IkVelocityLimitReason::Configured:
      return "configured";
    case IkVelocityLimitReason::ObservedMovement:
      return "observed_movement";
    case IkVelocityLimitReason::MarkerAgreement:
      return "marker_agreement";
  }
  return "unknown";
}

JointAngles analyticInverse(const Vec3& elbowRel, const Vec3& handRel, const IkSettings& s) {
  // The inverse geometric model of II.C, used as a seed: for a left arm mirror Z first
  // (algo/kinematics.md). Upper-arm direction d = Rz(θ1)·Rx(−θ2)·(−Y) = [s1c2, −c1c2, s2].
  const double zSign = s.side == Side::Left ? -1.0 : 1.0;
  const Vec3 e{elbowRel.x, elbowRel.y, zSign * elbowRel.z};
  const Vec3 h{handRel.x, handRel.y, zSign * handRel.z};
  const double le = ik_detail::norm(e);
  JointAngles theta{0, 0, 0, 0};
  if (le < 1e-9) return theta;
  theta[1] = std::asin(std::clamp(e.z / le, -1.0, 1.0));
  theta[0] = std::atan2(e.x, -e.y);
  // The other branch (θ2' = π − θ2, θ1' = θ1 + π) when the first leaves the ranges.
  auto inRange = [&](double v, int i) { return v >= s.minAngle_rad[i] && v <= s.maxAngle_rad[i]; };
  if (!inRange(theta[0], 0) || !inRange(theta[1], 1)) {
    double t1 = theta[0] + kPi;
    if (t1 > kPi) t1 -= 2 * kPi;
    const double t2 = kPi - theta[1];
    if (inRange(t1, 0) && inRange(t2, 1)) theta = {t1, t2, 0, 0};
  }
  const double s1 = std::sin(theta[0]), c1 = std::cos(theta[0]);
  const double s2 = std::sin(theta[1]), c2 = std::cos(theta[1]);
  const Vec3 f = ik_detail::sub(h, e);
  const double lf = ik_detail::norm(f);
  if (lf > 1e-9) {
    // u = (Rz(θ1)·Rx(−θ2))ᵀ f / |f| = Ry(θ3)·[s4, −c4, 0].
    const Vec3 u{(c1 * f.x + s1 * f.y) / lf, (-s1 * c2 * f.x + c1 * c2 * f.y - s2 * f.z) / lf,
                 (-s1 * s2 * f.x + c1 * s2 * f.y + c2 * f.z) / lf};
    theta[3] = std::acos(std::clamp(-u.y, -1.0, 1.0));
    theta[2] = std::sin(theta[3]) > 1e-6 ? std::atan2(-u.z, u.x) : 0.0;
  }
  for (int i = 0; i < 4; ++i) theta[i] = std::clamp(theta[i], s.minAngle_rad[i], s.maxAngle_rad[i]);
  return theta;
}

double ikObjective(const IkInput& input, const IkSettings& settings,
                   const std::vector<JointAngles>& theta) {
  ik_detail::Problem p = ik_detail::prepareProblem(input, settings);
  if (theta.size() != p.n) throw std::invalid_argument("ikObjective: theta has the wrong length");
  std::vector<JointAngles> th = theta;
  for (std::size_t t = 0; t < p.n; ++t)
    if (!std::isfinite(th[t][0])) p.solvable[t] = 0;
  ik_detail::updatePostureReferences(p, th);
  std::size_t count = 0;
  for (char s : p.solvable) count += s ? 1 : 0;
  return count ? ik_detail::objective(p, th).total() / static_cast<double>(count) : 0.0;
}

}  // namespace armcap::algo
