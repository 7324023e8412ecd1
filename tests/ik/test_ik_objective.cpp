// The IK objective's three uses (ik_problem.h): what the per-sample solve minimises
// (sampleObjective: one sample, its neighbours fixed), what the window solve minimises
// (objectiveTerms: a run of samples, the seams fixed) and the report's objective(). On a small
// random problem with every term present they must add up to the same J and change with
// their variables as J does, and each gradient must match central differences of its value.
#include "ik_problem.h"
#include "ik_synthetic.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>
#include <vector>

namespace armcap {
namespace {

using algo::JointAngles;
using algo::ik_detail::collectPinTargets;
using algo::ik_detail::objective;
using algo::ik_detail::ObjectiveParts;
using algo::ik_detail::objectiveTerms;
using algo::ik_detail::PinTarget;
using algo::ik_detail::Problem;
using algo::ik_detail::sampleObjective;

constexpr double kAgreement = 1e-12;  // relative, between sums of the same terms

// 2 s at ~30 Hz with uneven steps (the regularity weight depends on dt), the elbow hidden
// over 10-17 (hand seen: swivel reference), the hand over 30-34, the shoulder lost at 45
// (bridged) and both arm markers at 50 (an unsolvable sample inside the trajectory).
struct RandomProblem {
  Problem p;
  std::vector<JointAngles> theta;
};

RandomProblem makeRandomProblem(unsigned seed) {
  auto trial = testing::makeTrial(testing::smoothMotion, 2.0, 30.0, 0.004, seed);
  algo::IkInput& in = trial.input;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.008, 0.008), offset(-0.25, 0.25);
  for (std::size_t t = 1; t < in.time_s.size(); ++t) in.time_s[t] += jitter(rng);
  for (std::size_t t = 10; t < 18; ++t) in.elbow_m[t] = algo::kMissingVec3;
  for (std::size_t t = 30; t < 35; ++t) in.hand_m[t] = algo::kMissingVec3;
  in.shoulder_m[45] = algo::kMissingVec3;
  in.elbow_m[50] = in.hand_m[50] = algo::kMissingVec3;

  const algo::IkSettings settings;
  RandomProblem r{algo::ik_detail::prepareProblem(in, settings), {}};
  for (std::size_t t = 0; t < r.p.n; ++t) {
    JointAngles th = trial.truth_rad[t];
    for (int i = 0; i < 4; ++i)
      th[i] = std::clamp(th[i] + offset(rng), settings.minAngle_rad[i], settings.maxAngle_rad[i]);
    r.theta.push_back(
        r.p.solvable[t] ? th : JointAngles{algo::kNaN, algo::kNaN, algo::kNaN, algo::kNaN});
  }
  algo::ik_detail::updatePostureReferences(r.p, r.theta);
  return r;
}

// One evaluation the way the solvers make it: a sample (its neighbours asked for) or a
// window [first, last), with the pins acting there.
struct Scope {
  std::size_t first = 0, last = 0;
  bool previous = true, next = true;  // the sample's neighbours (sample scopes only)
  bool sample() const { return last == first + 1; }
};

double valueOf(const RandomProblem& r, const Scope& s, const double* x, double* grad = nullptr) {
  std::vector<PinTarget> pins;
  collectPinTargets(r.p, r.theta, s.first, s.last, true, pins);
  if (s.sample())
    return sampleObjective(r.p, r.theta, s.first, s.previous, s.next, pins.data(), pins.size(), x,
                           grad);
  return objectiveTerms(r.p, r.theta, s.first, s.last, pins.data(), pins.size(), x, grad).sum;
}

std::vector<double> anglesOf(const RandomProblem& r, const Scope& s) {
  std::vector<double> x;
  for (std::size_t t = s.first; t < s.last; ++t)
    x.insert(x.end(), r.theta[t].begin(), r.theta[t].end());
  return x;
}

bool isPinSource(const Problem& p, std::size_t t) {
  for (const auto& pin : p.pins)
    if (pin.source == t) return true;
  return false;
}

// Central differences of the scope's value in each of its variables, against its gradient.
void expectGradientMatches(const RandomProblem& r, const Scope& scope) {
  const std::vector<double> x = anglesOf(r, scope);
  std::vector<double> grad(x.size());
  valueOf(r, scope, x.data(), grad.data());
  double scale = 0.0;
  for (double g : grad) scale = std::max(scale, std::fabs(g));
  ASSERT_GT(scale, 0.0);
  constexpr double h = 1e-6;
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (!r.p.solvable[scope.first + k / 4]) continue;
    std::vector<double> up = x, down = x;
    up[k] += h;
    down[k] -= h;
    const double fd = (valueOf(r, scope, up.data()) - valueOf(r, scope, down.data())) / (2 * h);
    EXPECT_NEAR(grad[k], fd, 1e-6 * scale)
        << "variable " << k << " of samples [" << scope.first << ", " << scope.last << ")";
  }
}

TEST(IkObjective, ProblemHasEveryTerm) {
  const RandomProblem r = makeRandomProblem(3);
  const ObjectiveParts parts = objective(r.p, r.theta);
  EXPECT_GT(parts.marker, 0.0);
  EXPECT_GT(parts.smooth, 0.0);
  EXPECT_GT(parts.posture, 0.0);
  EXPECT_GT(parts.pin, 0.0);
  EXPECT_EQ(r.p.pins.size(), 4u);  // both ends of both occlusions
  EXPECT_FALSE(r.p.solvable[50]);
  EXPECT_TRUE(std::isfinite(r.p.swivelRef_rad[12]));
}

// Each sample with the regularity to its predecessor and its own pins takes every term of J
// once; a window over everything takes them all.
TEST(IkObjective, SamplesAndWindowAddUpToTheObjective) {
  for (unsigned seed : {3u, 4u, 5u}) {
    const RandomProblem r = makeRandomProblem(seed);
    const ObjectiveParts parts = objective(r.p, r.theta);
    const double whole = parts.total();
    ASSERT_TRUE(std::isfinite(whole));
    EXPECT_NEAR(parts.sum, whole, kAgreement * whole);
    double samples = 0.0;
    for (std::size_t t = 0; t < r.p.n; ++t)
      if (r.p.solvable[t]) samples += valueOf(r, {t, t + 1, true, false}, r.theta[t].data());
    EXPECT_NEAR(samples, whole, kAgreement * whole) << "seed " << seed;
    EXPECT_NEAR(valueOf(r, {0, r.p.n}, nullptr), whole, kAgreement * whole) << "seed " << seed;
  }
}

// What the per-sample solve (both neighbours fixed) and the window solve (the seams fixed)
// minimise changes with their variables exactly as J does, wherever no pin's source moves
// (a pin does not pull its source).
TEST(IkObjective, SampleAndWindowChangeAsTheObjective) {
  RandomProblem r = makeRandomProblem(4);
  const double whole = objective(r.p, r.theta).total();
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> step(-0.1, 0.1);
  std::vector<Scope> scopes;
  for (std::size_t t = 0; t < r.p.n; ++t)
    if (r.p.solvable[t] && !isPinSource(r.p, t)) scopes.push_back({t, t + 1, true, true});
  ASSERT_GT(scopes.size(), 50u);
  // Windows over each occlusion with its pinned ends, over the unsolvable sample, the ends.
  for (auto [a, b] :
       {std::pair<std::size_t, std::size_t>{10, 18}, {30, 35}, {46, 54}, {0, 8}, {52, 60}})
    scopes.push_back({a, b});
  for (const Scope& s : scopes) {
    const std::vector<double> x = anglesOf(r, s);
    std::vector<double> moved = x;
    for (double& v : moved) v += step(rng);
    const double change = valueOf(r, s, moved.data()) - valueOf(r, s, x.data());
    const std::vector<JointAngles> kept = r.theta;
    for (std::size_t t = s.first; t < s.last; ++t)
      for (int i = 0; i < 4; ++i)
        if (r.p.solvable[t]) r.theta[t][i] = moved[4 * (t - s.first) + i];
    const double objectiveChange = objective(r.p, r.theta).total() - whole;
    r.theta = kept;
    EXPECT_NEAR(change, objectiveChange, kAgreement * whole)
        << "samples [" << s.first << ", " << s.last << ")";
  }
}

TEST(IkObjective, GradientsMatchCentralDifferences) {
  const RandomProblem r = makeRandomProblem(5);
  // Samples: plain, elbow hidden with a swivel reference, pinned at an occlusion's first and
  // last sample, hand hidden, beside the unsolvable sample, the trajectory's ends.
  for (std::size_t t : {0ul, 5ul, 10ul, 12ul, 17ul, 30ul, 32ul, 49ul, 51ul, 59ul}) {
    expectGradientMatches(r, {t, t + 1, true, true});
    expectGradientMatches(r, {t, t + 1, true, false});
  }
  // Windows across each occlusion and across the unsolvable sample, seams included.
  for (auto [a, b] : {std::pair<std::size_t, std::size_t>{6, 20}, {28, 37}, {46, 54}})
    expectGradientMatches(r, {a, b});
}

}  // namespace
}  // namespace armcap
