// The IK objective's one composition (objectiveTerms of ik_problem.h) in the scopes its three
// users evaluate: the per-sample solve (one sample, its neighbours fixed), the window solve
// (a run of samples, the seams fixed) and the report's objective() (everything). On a small
// random problem with every term present they must add up to the same J, and each gradient
// must match central finite differences of its own value.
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
using algo::ik_detail::ObjectiveScope;
using algo::ik_detail::objectiveTerms;
using algo::ik_detail::PinTarget;
using algo::ik_detail::Problem;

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
    r.theta.push_back(r.p.solvable[t] ? th : JointAngles{algo::kNaN, algo::kNaN, algo::kNaN,
                                                         algo::kNaN});
  }
  algo::ik_detail::updatePostureReferences(r.p, r.theta);
  return r;
}

double totalOf(const RandomProblem& r, const ObjectiveScope& scope, const double* x,
               double* grad = nullptr) {
  return objectiveTerms(r.p, r.theta, scope, x, grad).total();
}

// Central differences of the scope's value in each of its variables, against its gradient.
void expectGradientMatches(const RandomProblem& r, ObjectiveScope scope) {
  const std::size_t nv = 4 * (scope.last - scope.first);
  std::vector<double> x(nv), grad(nv);
  for (std::size_t t = scope.first; t < scope.last; ++t)
    for (int i = 0; i < 4; ++i) x[4 * (t - scope.first) + i] = r.theta[t][i];
  totalOf(r, scope, x.data(), grad.data());
  double scale = 0.0;
  for (double g : grad) scale = std::max(scale, std::fabs(g));
  ASSERT_GT(scale, 0.0);
  constexpr double h = 1e-6;
  for (std::size_t k = 0; k < nv; ++k) {
    if (!r.p.solvable[scope.first + k / 4]) continue;
    std::vector<double> up = x, down = x;
    up[k] += h;
    down[k] -= h;
    const double fd = (totalOf(r, scope, up.data()) - totalOf(r, scope, down.data())) / (2 * h);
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

TEST(IkObjective, SampleAndWindowScopesAddUpToTheObjective) {
  for (unsigned seed : {3u, 4u, 5u}) {
    const RandomProblem r = makeRandomProblem(seed);
    const double whole = objective(r.p, r.theta).total();
    ASSERT_TRUE(std::isfinite(whole));

    // Every sample once with the regularity to its predecessor and its own pins: each term
    // of J exactly once.
    double samples = 0.0;
    std::vector<PinTarget> pins;
    for (std::size_t t = 0; t < r.p.n; ++t) {
      pins.clear();
      collectPinTargets(r.p, r.theta, t, t + 1, true, pins);
      samples += totalOf(r, {t, t + 1, true, false, pins.data(), pins.size()}, r.theta[t].data());
    }
    EXPECT_NEAR(samples, whole, kAgreement * whole) << "seed " << seed;

    // Consecutive windows of 8 (the solver's size) alike, and one window over everything
    // with both seams, as solveIkWholeTrajectory evaluates it.
    double windows = 0.0;
    for (std::size_t a = 0; a < r.p.n; a += 8) {
      const std::size_t b = std::min(a + 8, r.p.n);
      pins.clear();
      collectPinTargets(r.p, r.theta, a, b, true, pins);
      windows += totalOf(r, {a, b, true, false, pins.data(), pins.size()}, nullptr);
    }
    EXPECT_NEAR(windows, whole, kAgreement * whole) << "seed " << seed;
    pins.clear();
    collectPinTargets(r.p, r.theta, 0, r.p.n, true, pins);
    EXPECT_NEAR(totalOf(r, {0, r.p.n, true, true, pins.data(), pins.size()}, nullptr), whole,
                kAgreement * whole);
  }
}

// What the per-sample solve minimises (both neighbours fixed) changes with θ(t) exactly as
// J does, at every sample that is no pin's source (a pin's source is not pulled by it).
TEST(IkObjective, SampleScopeChangesAsTheObjective) {
  RandomProblem r = makeRandomProblem(4);
  const double whole = objective(r.p, r.theta).total();
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> step(-0.1, 0.1);
  std::vector<PinTarget> pins;
  int checked = 0;
  for (std::size_t t = 0; t < r.p.n; ++t) {
    bool source = false;
    for (const auto& pin : r.p.pins) source = source || pin.source == t;
    if (!r.p.solvable[t] || source) continue;
    pins.clear();
    collectPinTargets(r.p, r.theta, t, t + 1, true, pins);
    const ObjectiveScope scope{t, t + 1, true, true, pins.data(), pins.size()};
    JointAngles moved = r.theta[t];
    for (double& v : moved) v += step(rng);
    const double sampleChange = totalOf(r, scope, moved.data()) - totalOf(r, scope, nullptr);
    const JointAngles kept = r.theta[t];
    r.theta[t] = moved;
    const double objectiveChange = objective(r.p, r.theta).total() - whole;
    r.theta[t] = kept;
    EXPECT_NEAR(sampleChange, objectiveChange, kAgreement * whole) << "sample " << t;
    ++checked;
  }
  EXPECT_GT(checked, 50);
}

TEST(IkObjective, GradientsMatchCentralDifferences) {
  const RandomProblem r = makeRandomProblem(5);
  std::vector<PinTarget> pins;
  // Samples: plain, elbow hidden with a swivel reference, pinned at an occlusion's first and
  // last sample, hand hidden, next to the unsolvable sample, the trajectory's ends.
  for (std::size_t t : {0ul, 5ul, 10ul, 12ul, 17ul, 30ul, 32ul, 49ul, 51ul, 59ul}) {
    pins.clear();
    collectPinTargets(r.p, r.theta, t, t + 1, true, pins);
    expectGradientMatches(r, {t, t + 1, true, true, pins.data(), pins.size()});
    expectGradientMatches(r, {t, t + 1, true, false, pins.data(), pins.size()});
  }
  // Windows across each occlusion and across the unsolvable sample, seams included.
  for (auto [a, b] : {std::pair<std::size_t, std::size_t>{6, 20}, {28, 37}, {46, 54}}) {
    pins.clear();
    collectPinTargets(r.p, r.theta, a, b, true, pins);
    expectGradientMatches(r, {a, b, true, true, pins.data(), pins.size()});
  }
}

}  // namespace
}  // namespace armcap
