// Internal to algo_ik: the IK problem of ik.h prepared for solving (terms, weights, pins).
#pragma once

#include <armcap/algo/dynamics.h>
#include <armcap/algo/ik.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace armcap::algo::ik_detail {

inline constexpr std::size_t kNone = static_cast<std::size_t>(-1);

/// Pin (4a)/(4b): the model position of `marker` at sample `pinned` must equal the one of
/// the same marker at sample `source` (the last sample before / first after an occlusion).
struct Pin {
  std::size_t pinned = kNone;
  std::size_t source = kNone;
  bool hand = false;  ///< false: elbow P4 (4a, 4b); true: hand P5 (the mirror case)
};

/// Everything the cost and constraint evaluations need, built once per solve.
struct Problem {
  IkSettings settings;
  ArmInertia inertia;
  std::size_t n = 0;
  std::vector<double> time_s;
  std::vector<Vec3> elbowRel_m;  ///< Mk1 − Mk3, NaN when missing
  std::vector<Vec3> handRel_m;   ///< Mk2 − Mk3, NaN when missing
  std::vector<std::uint16_t> flags;
  std::vector<char> solvable;  ///< enough is known to estimate θ at this sample
  double elbowWeight = 0.0;    ///< α / ΔM1 of cost (1)
  double handWeight = 0.0;     ///< β / ΔM2 of cost (1)
  double elbowRange_m = 0.0, handRange_m = 0.0;
  double velocityLimit_radps = 0.0;     ///< (2c) in use
  JointAngles range_rad{};              ///< θmax − θmin, normalises cost (3)
  std::vector<JointAngles> postureRef;  ///< θref of cost (3); valid where hasRef
  std::vector<char> hasRef;
  /// Elbow swivel angle of the reference for elbow-occluded samples (NaN: none), rad.
  std::vector<double> swivelRef_rad;
  /// The swivels the session showed: every sample with both the elbow and the hand seen,
  /// sorted by the hand's x (relative to the shoulder), for swivelSeenNear().
  std::vector<Vec3> seenHand_m;
  std::vector<double> seenSwivel_rad;
  /// swivelSeenNear() of the hand at each sample, computed when first needed (weight < 0:
  /// not yet).
  std::vector<double> nearSwivel_rad, nearWeight;
  std::vector<Pin> pins;
  std::vector<std::vector<std::size_t>> pinsOf;  ///< pins each sample takes part in
  std::vector<IkOcclusion> occlusions;

  /// Weight of the regularity term between samples t−1 and t (0 if either is unsolvable).
  double smoothWeight(std::size_t t) const;
  /// Velocity bound (rad) on |θ(t) − θ(t−1)|.
  double maxStep_rad(std::size_t t) const {
    return velocityLimit_radps * (time_s[t] - time_s[t - 1]);
  }
  /// Samples t−1, t, t+1 all solvable: the torque (2b) of t is defined.
  bool hasTorque(std::size_t t) const {
    return t > 0 && t + 1 < n && solvable[t - 1] && solvable[t] && solvable[t + 1];
  }
};

/// Validates input and settings (std::invalid_argument) and fills the problem: relative
/// positions, shoulder bridging, ΔM, flags, occlusion segments and pins. Posture
/// references are set later (updatePostureReferences) once θ is known around occlusions.
Problem prepareProblem(const IkInput& input, const IkSettings& settings);

/// θref of cost (3) for occluded samples: the estimate just before the occlusion (the
/// paper's θ_oc) blended linearly in time towards the estimate just after it.
void updatePostureReferences(Problem& problem, const std::vector<JointAngles>& theta);

/// Swivel angle (rad) of the elbow about the shoulder→hand axis, 0 when the elbow is as
/// low as it can be (its circle's point nearest −Y), both relative to the shoulder.
double swivelAngle(const Vec3& elbowRel, const Vec3& handRel);
/// What the session showed of the swivel with the hand near the hand of sample t: the
/// circular mean of the seen samples' swivels, Gaussian-weighted by the distance between
/// their hands and this one (sigma IkSettings::occlusionSwivelRadius_m), and the sum of
/// those weights (0: nothing seen near). Cached in nearSwivel_rad / nearWeight.
double swivelSeenNear(Problem& p, std::size_t t, double& weight);
/// The elbow point of swivel angle φ for a hand at handRel and the model's lengths.
Vec3 elbowAtSwivel(const Problem& p, const Vec3& handRel, double swivel_rad);

// The objective's terms, each defined once here with its gradient, and their sums for the
// three uses: the per-sample solve (sampleObjective), the window solve and the report
// (objectiveTerms). A term adds its gradient to `grad` where that is not null.

/// Marker cost (1) of one sample (unnormalised).
double markerTerm(const Problem& p, std::size_t t, const JointAngles& theta, double* grad);
/// Posture term of cost (3) of one sample.
double postureTerm(const Problem& p, std::size_t t, const JointAngles& theta, double* grad);
/// Regularity of one joint between samples t − 1 and t: weight · (θ(t) − θ(t−1))² with
/// weight = Problem::smoothWeight(t), the gradient wrt θ(t−1) (before) and θ(t) (at).
inline double smoothTerm(double weight, double before, double at, double* gradBefore,
                         double* gradAt) {
  const double d = at - before;
  if (gradAt) *gradAt += 2 * weight * d;
  if (gradBefore) *gradBefore -= 2 * weight * d;
  return weight * d * d;
}
/// Model point of a pin's marker and its Jacobian.
Vec3 pinPoint(const Problem& p, const Pin& pin, const JointAngles& theta,
              std::array<double, 12>* jacobian);
/// Pin term (4a/4b): weight · |P(θ) − target|² / l², P the pin's model point of the pinned
/// sample at θ, gradient wrt θ.
double pinTerm(const Problem& p, const Pin& pin, const JointAngles& theta, const Vec3& target,
               double* grad);

/// A pin with its source sample's model point, held fixed while the pinned sample moves:
/// pins pull the occluded sample only, never the sample where the marker is seen.
struct PinTarget {
  const Pin* pin = nullptr;
  Vec3 point{};
};
/// Appends to out, in the order of Problem::pins, the pins acting on samples [first, last):
/// pinned there, both samples solvable and the source estimated (θ finite), with the
/// source's point at theta; without sourcesAfter, not those whose source is at or after
/// `last` (not estimated yet in a causal pass).
void collectPinTargets(const Problem& p, const std::vector<JointAngles>& theta, std::size_t first,
                       std::size_t last, bool sourcesAfter, std::vector<PinTarget>& out);

/// What the per-sample solve minimises, θ(t) = x: the sample's cost (1) and (3), the
/// regularity towards the fixed neighbours asked for (t − 1, t + 1, where they exist) and
/// the given pins (pinned at t). grad (4) is overwritten if not null. Allocates nothing.
double sampleObjective(const Problem& p, const std::vector<JointAngles>& theta, std::size_t t,
                       bool previous, bool next, const PinTarget* pins, std::size_t pinCount,
                       const double* x, double* grad);

/// The objective (unnormalised; J = total / n) by part, and `sum`: the same terms added in
/// the order they are evaluated, what the window solve minimises (total() regroups them,
/// equal but for rounding).
struct ObjectiveParts {
  double marker = 0.0, smooth = 0.0, posture = 0.0, pin = 0.0;
  double sum = 0.0;
  double total() const { return marker + smooth + posture + pin; }
};
/// The terms that involve samples [first, last): their cost (1) and (3), the regularity of
/// every pair of consecutive samples with one of them inside (across the seams too, the
/// samples outside fixed) and the given pins (pinned inside). θ inside from x (4 a sample,
/// in order; null: from theta), outside from theta; grad (4 a sample inside) is overwritten
/// if not null. Unsolvable samples add nothing. Allocates nothing.
ObjectiveParts objectiveTerms(const Problem& p, const std::vector<JointAngles>& theta,
                              std::size_t first, std::size_t last, const PinTarget* pins,
                              std::size_t pinCount, const double* x, double* grad);
/// The whole objective of theta: objectiveTerms() over every sample and pin.
ObjectiveParts objective(const Problem& p, const std::vector<JointAngles>& theta);

/// θ̇ and θ̈ of sample t by central differences (hasTorque(t) must hold), and the torque (2b).
void finiteDifferences(const Problem& p, const std::vector<JointAngles>& theta, std::size_t t,
                       JointAngles& qd, JointAngles& qdd);
JointAngles torqueAt(const Problem& p, const std::vector<JointAngles>& theta, std::size_t t);

/// Whether the markers determine joint `joint` (0..3) at posture θ: θ2 and θ4 always; θ1 not
/// near the Z-X-Y gimbal (it then shares its axis with θ3); θ3 neither near the gimbal nor
/// with the elbow nearly straight (then it moves no marker).
bool jointObservable(const IkSettings& s, const JointAngles& theta, int joint);

/// The fastest movement the markers show: the largest least-squares slope over 7 fully
/// observed samples of the per-sample fit, over the joints observable at all 7 (noise-robust
/// enough to tell a fast movement from jitter), with the joint and the middle sample.
struct ObservedSpeed {
  double speed_radps = 0.0;
  int joint = -1;
  std::size_t sample = kNone;
};
ObservedSpeed fastestObservedMovement(const Problem& p, const std::vector<JointAngles>& theta);

/// Largest marker residual (m) of θ at sample t over the markers seen there (0: none seen).
double markerMisfit(const Problem& p, std::size_t t, const JointAngles& theta);

/// Fills samples (angles, model points, residuals, torques, flags) and the report
/// statistics from the final trajectory; per-sample statuses come from the solver.
void finalizeResult(const Problem& p, const std::vector<JointAngles>& theta,
                    const std::vector<IkStatus>& sampleStatus, IkResult& result);

/// Worst of two statuses (Converged < ConvergedRoundoff < MaxIterations < Infeasible < Failed).
IkStatus worse(IkStatus a, IkStatus b);

/// Analytic inverse with the settings' lengths and side (see ik.h).
JointAngles analyticSeed(const Problem& p, std::size_t t, const JointAngles* previous);

}  // namespace armcap::algo::ik_detail
