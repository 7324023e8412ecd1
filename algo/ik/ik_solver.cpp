// SLSQP (NLopt) solution of the IK of ik.h in linear time: per-sample sweeps + windows.
//
// Why not one SLSQP over the whole trajectory, as the paper does: its dense QP subproblem
// makes each iteration cubic in the 4N variables (N = 100: 10-15 s; N = 300: minutes).
// Cost (1), cost (3) and constraint (2a) are sums / boxes of per-sample terms; only the
// temporal regularity, the pins (4a, 4b), the velocity limit (2c, a difference of neighbours)
// and the torque limit (2b, a 3-sample stencil) couple samples. So:
//   1. A causal pass: each sample alone (4 variables, SLSQP, analytic gradients from the
//      Jacobians of arm_model.h), warm-started from the previous sample, regularised towards
//      it, with (2a) as bounds and no (2c): what the markers show. The limit (2c) used is at
//      least 1.1 times its fastest movement over the joints the markers determine, and is
//      raised further while passes 2-3 leave a seen marker over 5 mm farther from the model
//      than this fit where (2c) is active (passes 2-3 then re-run). θ3 where the elbow is
//      straight (it moves no marker) is bridged between its neighbours first. Occluded
//      samples are then re-solved from θref (cost 3), which knows both ends of the occlusion.
//      A solve ending with a seen marker > 3 cm off restarts from the inverse geometric model.
//   2. Gauss–Seidel sweeps, alternately forward and backward: each sample re-solved with
//      both neighbours fixed, so the regularity, the pins and (2c) (as a box around each
//      neighbour) are exact for it. Only samples whose neighbourhood changed are re-solved.
//      Sweeping converges to the joint optimum where the coupling constraints are inactive.
//      Where neighbours end up too far apart for (2c) (a strict limit below the movement's
//      speed), a forward pass bounding each sample by its predecessor restores feasibility.
//   3. Where (2c) is active or (2b) close to its limit, moving one sample at a time can stall,
//      so overlapping windows of W samples (default 8, i.e. 32 variables) are re-solved
//      jointly by SLSQP with the samples just outside held fixed (continuity at the seams),
//      warm-started from the sweep result. A window's result is kept only if it is feasible
//      and not worse.
// Work is O(N) (a bounded number of sweeps, windows only where constraints bind) and memory
// O(N): bench_ik measures 65-71 µs of CPU per sample from 10 s to 600 s (6 Hz low-passed
// input; 600 s in 1.3 s), and test_ik_windowed holds J within 1% of the whole SLSQP solve
// (+0.10% at N = 100).
//
// Constraint (2d) of the paper, (P4 + P5)² = l1 + l2, equates squared metres with metres and
// is not what it means; its intent (constant segment lengths, Tao & Hu) holds by construction
// here: the model has fixed l1 and l2, so |P4| = l1 and |P5 − P4| = l2 at every sample.
#include "ik_problem.h"

#include <nlopt.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace armcap::algo {
namespace {

using namespace ik_detail;

IkStatus statusFrom(nlopt_result r) {
  switch (r) {
    case NLOPT_SUCCESS:
    case NLOPT_STOPVAL_REACHED:
    case NLOPT_FTOL_REACHED:
    case NLOPT_XTOL_REACHED:
      return IkStatus::Converged;
    case NLOPT_ROUNDOFF_LIMITED:
      return IkStatus::ConvergedRoundoff;
    case NLOPT_MAXEVAL_REACHED:
    case NLOPT_MAXTIME_REACHED:
      return IkStatus::MaxIterations;
    default:
      return IkStatus::Failed;
  }
}

/// One NLopt SLSQP object, created once and reused (creation allocates).
class Slsqp {
 public:
  explicit Slsqp(unsigned n) : opt_(nlopt_create(NLOPT_LD_SLSQP, n)) {}
  ~Slsqp() { nlopt_destroy(opt_); }
  Slsqp(const Slsqp&) = delete;
  Slsqp& operator=(const Slsqp&) = delete;
  nlopt_opt get() const { return opt_; }

 private:
  nlopt_opt opt_;
};

// ---- per-sample subproblem --------------------------------------------------------------

struct SampleContext {
  const Problem* p = nullptr;
  const std::vector<JointAngles>* theta = nullptr;  // the neighbours, fixed during the solve
  std::size_t t = 0;
  bool previous = false, next = false;
  const std::vector<PinTarget>* pins = nullptr;
};

double sampleCost(const SampleContext& c, const double* x, double* grad) {
  return ik_detail::sampleObjective(*c.p, *c.theta, c.t, c.previous, c.next, c.pins->data(),
                                    c.pins->size(), x, grad);
}

double nloptSampleObjective(unsigned, const double* x, double* grad, void* data) {
  return sampleCost(*static_cast<const SampleContext*>(data), x, grad);
}

}  // namespace

// The solver state of one solveIk call.
class IkSolver {
 public:
  IkSolver(Problem& p, std::vector<JointAngles>& theta, std::vector<IkStatus>& status,
           IkReport& report)
      : p_(p), theta_(theta), status_(status), report_(report), sample_(4) {
    nlopt_set_ftol_rel(sample_.get(), 1e-10);
    nlopt_set_xtol_abs1(sample_.get(), 1e-8);
    nlopt_set_maxeval(sample_.get(), p.settings.maxIterationsPerSample);
  }

  /// Which neighbours a per-sample solve sees, and whether (2c) bounds it around them.
  struct Neighbours {
    bool previous = true;
    bool next = true;
    bool velocityBox = true;
  };
  static constexpr Neighbours kCausal{true, false, false};      // pass 1
  static constexpr Neighbours kCausalBoxed{true, false, true};  // feasibility repair
  static constexpr Neighbours kAlone{false, false, false};      // occlusion restart
  static constexpr Neighbours kBoth{true, true, true};          // Gauss–Seidel sweeps

  /// Solves sample t with its neighbours fixed (see Neighbours). Returns max |Δθ|.
  double solveSample(std::size_t t, Neighbours use, const JointAngles& start) {
    const bool prevOk = use.previous && t > 0 && p_.solvable[t - 1];
    const bool nextOk = use.next && t + 1 < p_.n && p_.solvable[t + 1];
    double lo[4], hi[4];
    for (int i = 0; i < 4; ++i) {
      lo[i] = p_.settings.minAngle_rad[i];
      hi[i] = p_.settings.maxAngle_rad[i];
    }
    if (prevOk && use.velocityBox) clampBox(lo, hi, theta_[t - 1], p_.maxStep_rad(t));
    if (nextOk && use.velocityBox) clampBox(lo, hi, theta_[t + 1], p_.maxStep_rad(t + 1));
    // Without the next neighbour (a causal pass) the samples after t are not estimated yet.
    samplePins_.clear();
    collectPinTargets(p_, theta_, t, t + 1, use.next, samplePins_);
    SampleContext c;
    c.p = &p_;
    c.theta = &theta_;
    c.t = t;
    c.previous = prevOk;
    c.next = nextOk;
    c.pins = &samplePins_;
    double x[4];
    for (int i = 0; i < 4; ++i) x[i] = std::clamp(start[i], lo[i], hi[i]);
    nlopt_set_lower_bounds(sample_.get(), lo);
    nlopt_set_upper_bounds(sample_.get(), hi);
    nlopt_set_min_objective(sample_.get(), nloptSampleObjective, &c);
    double startCost = sampleCost(c, x, nullptr);
    double xs[4] = {x[0], x[1], x[2], x[3]};
    double cost = 0.0;
    // SLSQP sometimes stops on its f tolerance far from the minimum after a long step (its
    // quasi-Newton Hessian is still poor); restart it while the projected gradient is not
    // small. Warm-started samples need no restart.
    nlopt_result r = NLOPT_FAILURE;
    for (int attempt = 0; attempt < 4; ++attempt) {
      r = nlopt_optimize(sample_.get(), x, &cost);
      if (r < 0 && r != NLOPT_ROUNDOFF_LIMITED) break;
      double g[4];
      sampleCost(c, x, g);
      double norm2 = 0.0;
      for (int i = 0; i < 4; ++i) {
        const bool atLo = x[i] <= lo[i] + 1e-12 && g[i] > 0;
        const bool atHi = x[i] >= hi[i] - 1e-12 && g[i] < 0;
        if (!atLo && !atHi) norm2 += g[i] * g[i];
      }
      if (norm2 < 1e-10) break;
    }
    ++report_.perSampleSolves;
    IkStatus st = statusFrom(r);
    if (st == IkStatus::Failed || !std::isfinite(cost) || cost > startCost) {
      std::copy(xs, xs + 4, x);  // keep the (feasible) start
      cost = startCost;
    }
    // A start far from the answer (after an occlusion, a fast move) can end in a local
    // minimum of the 4-variable cost with a marker centimetres off; where both markers are
    // seen, the inverse geometric model is a second start and the better result is kept.
    if (!seeding_ && misfit(t, x) > kRestartResidual_m) {
      double y[4];
      const JointAngles seed = analyticSeed(p_, t, nullptr);
      for (int i = 0; i < 4; ++i) y[i] = std::clamp(seed[i], lo[i], hi[i]);
      double other = 0.0;
      const nlopt_result r2 = nlopt_optimize(sample_.get(), y, &other);
      ++report_.perSampleSolves;
      if (std::isfinite(other) && other < cost && statusFrom(r2) != IkStatus::Failed) {
        std::copy(y, y + 4, x);
        cost = other;
        st = statusFrom(r2);
      }
    }
    status_[t] = st;
    lastCost_ = cost;
    double change = 0.0;
    for (int i = 0; i < 4; ++i) {
      change = std::max(change, std::fabs(x[i] - theta_[t][i]));
      theta_[t][i] = x[i];
    }
    return std::isfinite(change) ? change : 1.0;
  }

  double lastCost() const { return lastCost_; }
  /// While true (multi-start seeding), solveSample does not try the analytic restart.
  void setSeeding(bool seeding) { seeding_ = seeding; }

  /// Re-solves samples [first, first + count) jointly (constraints 2a-2c, all terms), the
  /// samples just outside fixed. Keeps the result only if feasible and not worse.
  /// relativeTolerance: SLSQP's f tolerance (x tolerance 100 times it, in rad); windows use
  /// 1e-7 (their seams are re-solved anyway), the whole-trajectory reference 1e-10.
  IkWindow solveWindow(std::size_t first, std::size_t count, bool includeTorque, int maxEval,
                       double relativeTolerance);

  // Window evaluation (public for the NLopt callbacks).
  struct Window {
    IkSolver* solver;
    std::size_t a, b;                  // free samples [a, b)
    std::vector<std::size_t> pairs;    // t: (2c) between t − 1 and t
    std::vector<std::size_t> torques;  // t: (2b) at t
    std::vector<PinTarget> pins;       // pins whose occluded sample is in the window
  };
  double windowCost(const Window& w, const double* x, double* grad);
  void windowVelocity(const Window& w, const double* x, double* result, double* grad);
  void windowTorque(const Window& w, const double* x, double* result, double* grad);
  /// Largest (2c) violation in rad and (2b) violation in N·m over the window's constraints.
  void windowViolation(const Window& w, double& velocity_rad, double& torque_Nm);

 private:
  static void clampBox(double* lo, double* hi, const JointAngles& neighbour, double step) {
    for (int i = 0; i < 4; ++i) {
      lo[i] = std::max(lo[i], neighbour[i] - step);
      hi[i] = std::min(hi[i], neighbour[i] + step);
      if (lo[i] > hi[i]) {  // neighbours too far apart for (2c): the windows resolve it
        const double mid = 0.5 * (lo[i] + hi[i]);
        lo[i] = hi[i] = mid;
      }
    }
  }

  // Largest marker residual (m) at x where both markers are seen, else 0.
  double misfit(std::size_t t, const double* x) const {
    if (isMissing(p_.elbowRel_m[t]) || isMissing(p_.handRel_m[t])) return 0.0;
    return markerMisfit(p_, t, {x[0], x[1], x[2], x[3]});
  }
  static constexpr double kRestartResidual_m = 0.03;

  bool seeding_ = false;
  Problem& p_;
  std::vector<JointAngles>& theta_;
  std::vector<IkStatus>& status_;
  IkReport& report_;
  Slsqp sample_;
  double lastCost_ = 0.0;
  std::vector<PinTarget> samplePins_;  // the pins of the sample being solved, reused
};

namespace {

void load(IkSolver::Window& w, std::vector<JointAngles>& theta, const double* x) {
  for (std::size_t t = w.a; t < w.b; ++t)
    for (int i = 0; i < 4; ++i) theta[t][i] = x[4 * (t - w.a) + i];
}

double windowObjective(unsigned, const double* x, double* grad, void* data) {
  auto* w = static_cast<IkSolver::Window*>(data);
  return w->solver->windowCost(*w, x, grad);
}
void windowVelocityConstraint(unsigned, double* result, unsigned, const double* x, double* grad,
                              void* data) {
  auto* w = static_cast<IkSolver::Window*>(data);
  w->solver->windowVelocity(*w, x, result, grad);
}
void windowTorqueConstraint(unsigned, double* result, unsigned, const double* x, double* grad,
                            void* data) {
  auto* w = static_cast<IkSolver::Window*>(data);
  w->solver->windowTorque(*w, x, result, grad);
}

}  // namespace

double IkSolver::windowCost(const Window& w, const double* x, double* grad) {
  return objectiveTerms(p_, theta_, w.a, w.b, w.pins.data(), w.pins.size(), x, grad).sum;
}

void IkSolver::windowVelocity(const Window& w, const double* x, double* result, double* grad) {
  load(const_cast<Window&>(w), theta_, x);
  const std::size_t nv = 4 * (w.b - w.a);
  if (grad) std::fill(grad, grad + 8 * w.pairs.size() * nv, 0.0);
  // Constraint (2c): ±(θ(t) − θ(t−1)) − θ̇max·dt ≤ 0, per joint.
  for (std::size_t k = 0; k < w.pairs.size(); ++k) {
    const std::size_t t = w.pairs[k];
    const double step = p_.maxStep_rad(t);
    for (int i = 0; i < 4; ++i) {
      const double d = theta_[t][i] - theta_[t - 1][i];
      const std::size_t row = 8 * k + 2 * i;
      result[row] = d - step;
      result[row + 1] = -d - step;
      if (!grad) continue;
      if (t >= w.a && t < w.b) {
        grad[row * nv + 4 * (t - w.a) + i] = 1.0;
        grad[(row + 1) * nv + 4 * (t - w.a) + i] = -1.0;
      }
      if (t - 1 >= w.a && t - 1 < w.b) {
        grad[row * nv + 4 * (t - 1 - w.a) + i] = -1.0;
        grad[(row + 1) * nv + 4 * (t - 1 - w.a) + i] = 1.0;
      }
    }
  }
}

void IkSolver::windowTorque(const Window& w, const double* x, double* result, double* grad) {
  load(const_cast<Window&>(w), theta_, x);
  const std::size_t nv = 4 * (w.b - w.a);
  if (grad) std::fill(grad, grad + 8 * w.torques.size() * nv, 0.0);
  const double limit = p_.settings.maxJointTorque_Nm;
  // Constraint (2b): ±Γ_k(θ, θ̇, θ̈) − Γmax ≤ 0 with the central differences of
  // finiteDifferences(); chain rule through the 3-sample stencil.
  for (std::size_t k = 0; k < w.torques.size(); ++k) {
    const std::size_t t = w.torques[k];
    JointAngles qd{}, qdd{};
    finiteDifferences(p_, theta_, t, qd, qdd);
    TorqueDerivatives d;
    const JointAngles tau = inverseDynamics(p_.inertia, theta_[t], qd, qdd, p_.settings.side, d);
    const double ha = p_.time_s[t] - p_.time_s[t - 1], hb = p_.time_s[t + 1] - p_.time_s[t];
    const double s = 2.0 / (ha + hb);
    // d(qd)/dθ and d(qdd)/dθ at samples t−1, t, t+1.
    const double dqd[3] = {-1.0 / (ha + hb), 0.0, 1.0 / (ha + hb)};
    const double dqdd[3] = {s / ha, -s * (1.0 / ha + 1.0 / hb), s / hb};
    for (int j = 0; j < 4; ++j) {
      const std::size_t row = 8 * k + 2 * j;
      result[row] = tau[j] - limit;
      result[row + 1] = -tau[j] - limit;
      if (!grad) continue;
      for (int o = 0; o < 3; ++o) {
        const std::size_t u = t - 1 + o;
        if (u < w.a || u >= w.b) continue;
        for (int i = 0; i < 4; ++i) {
          double g = dqd[o] * d.dTorque_dqd[4 * j + i] + dqdd[o] * d.dTorque_dqdd[4 * j + i];
          if (o == 1) g += d.dTorque_dq[4 * j + i];
          grad[row * nv + 4 * (u - w.a) + i] = g;
          grad[(row + 1) * nv + 4 * (u - w.a) + i] = -g;
        }
      }
    }
  }
}

void IkSolver::windowViolation(const Window& w, double& velocity_rad, double& torque_Nm) {
  velocity_rad = 0.0;
  torque_Nm = 0.0;
  for (std::size_t t : w.pairs)
    for (int i = 0; i < 4; ++i)
      velocity_rad =
          std::max(velocity_rad, std::fabs(theta_[t][i] - theta_[t - 1][i]) - p_.maxStep_rad(t));
  for (std::size_t t : w.torques) {
    const JointAngles tau = torqueAt(p_, theta_, t);
    for (int i = 0; i < 4; ++i)
      torque_Nm = std::max(torque_Nm, std::fabs(tau[i]) - p_.settings.maxJointTorque_Nm);
  }
}

IkWindow IkSolver::solveWindow(std::size_t first, std::size_t count, bool includeTorque,
                               int maxEval, double relativeTolerance) {
  Window w{this, first, first + count, {}, {}, {}};
  for (std::size_t t = std::max<std::size_t>(w.a, 1); t <= w.b && t < p_.n; ++t)
    if (p_.solvable[t] && p_.solvable[t - 1]) w.pairs.push_back(t);
  if (includeTorque)
    for (std::size_t t = w.a > 0 ? w.a - 1 : 0; t <= w.b && t < p_.n; ++t)
      if (p_.hasTorque(t)) w.torques.push_back(t);
  collectPinTargets(p_, theta_, w.a, w.b, true, w.pins);
  const unsigned nv = static_cast<unsigned>(4 * count);
  std::vector<double> x(nv), lo(nv), hi(nv), original(nv);
  for (std::size_t t = w.a; t < w.b; ++t)
    for (int i = 0; i < 4; ++i) {
      x[4 * (t - w.a) + i] = theta_[t][i];
      lo[4 * (t - w.a) + i] = p_.settings.minAngle_rad[i];
      hi[4 * (t - w.a) + i] = p_.settings.maxAngle_rad[i];
    }
  original = x;

  IkWindow out;
  out.first = first;
  out.count = count;
  double vel0 = 0, tor0 = 0;
  out.costBefore = windowCost(w, x.data(), nullptr);
  windowViolation(w, vel0, tor0);

  Slsqp opt(nv);
  nlopt_set_lower_bounds(opt.get(), lo.data());
  nlopt_set_upper_bounds(opt.get(), hi.data());
  nlopt_set_min_objective(opt.get(), windowObjective, &w);
  if (!w.pairs.empty())
    nlopt_add_inequality_mconstraint(opt.get(), static_cast<unsigned>(8 * w.pairs.size()),
                                     windowVelocityConstraint, &w, nullptr);
  if (!w.torques.empty())
    nlopt_add_inequality_mconstraint(opt.get(), static_cast<unsigned>(8 * w.torques.size()),
                                     windowTorqueConstraint, &w, nullptr);
  nlopt_set_ftol_rel(opt.get(), relativeTolerance);
  nlopt_set_xtol_abs1(opt.get(), 100 * relativeTolerance);
  nlopt_set_maxeval(opt.get(), maxEval);
  double cost = 0.0;
  const nlopt_result r = nlopt_optimize(opt.get(), x.data(), &cost);
  out.status = statusFrom(r);
  out.evaluations = nlopt_get_numevals(opt.get());

  load(w, theta_, x.data());
  double vel1 = 0, tor1 = 0;
  cost = windowCost(w, x.data(), nullptr);
  windowViolation(w, vel1, tor1);
  const bool feasible0 = vel0 <= 1e-6 && tor0 <= 1e-4;
  const bool feasible1 = vel1 <= 1e-6 && tor1 <= 1e-4 && std::isfinite(cost);
  const bool accept =
      (feasible1 && (!feasible0 || cost <= out.costBefore)) ||
      (!feasible1 && !feasible0 && std::isfinite(cost) && vel1 + 1e-3 * tor1 < vel0 + 1e-3 * tor0);
  if (!feasible1 && out.status != IkStatus::Failed) out.status = IkStatus::Infeasible;
  if (!accept) load(w, theta_, original.data());
  out.costAfter = accept ? cost : out.costBefore;
  if (accept)
    for (std::size_t t = w.a; t < w.b; ++t) status_[t] = out.status;
  report_.windowVariables = std::max<std::size_t>(report_.windowVariables, nv);
  return out;
}

namespace {

// Pass 1 seed after a start or a gap: the analytic inverse and two other shoulder
// rotations (θ3 is weakly determined near a straight elbow); the best fit wins.
void seedAndSolve(IkSolver& solver, const Problem& p, std::vector<JointAngles>& theta,
                  std::size_t t) {
  const JointAngles seed = analyticSeed(p, t, nullptr);
  solver.setSeeding(true);
  JointAngles best = seed;
  double bestCost = 1e300;
  for (double offset : {0.0, -kPi / 4, kPi / 4}) {
    JointAngles start = seed;
    start[2] += offset;
    theta[t] = start;
    solver.solveSample(t, IkSolver::kCausal, start);
    if (solver.lastCost() < bestCost) {
      bestCost = solver.lastCost();
      best = theta[t];
    }
  }
  theta[t] = best;
  solver.setSeeding(false);
}

void report(const IkProgress& progress, double fraction) {
  if (progress) progress(std::min(1.0, fraction));
}

// Passes 2 and 3 from the per-sample fit in theta, under the velocity limit of p.
void constrainedPasses(IkSolver& solver, Problem& p, std::vector<JointAngles>& theta,
                       IkResult& result, const IkProgress& progress) {
  result.report.windows.clear();  // they describe the final trajectory only
  // Pass 2: Gauss–Seidel sweeps with both neighbours.
  std::vector<char> dirty(p.solvable.begin(), p.solvable.end());
  auto sweeps = [&](int maxSweeps) {
    double cost = objective(p, theta).total();
    for (int sweep = 0; sweep < maxSweeps; ++sweep) {
      report(progress, 0.3 + 0.5 * result.report.sweeps / std::max(1, p.settings.maxSweeps + 2));
      const bool forward = sweep % 2 == 0;
      bool any = false;
      for (std::size_t k = 0; k < p.n; ++k) {
        const std::size_t t = forward ? k : p.n - 1 - k;
        if (!dirty[t]) continue;
        dirty[t] = 0;
        if (solver.solveSample(t, IkSolver::kBoth, theta[t]) <= 1e-9) continue;
        any = true;
        if (t > 0 && p.solvable[t - 1]) dirty[t - 1] = 1;
        if (t + 1 < p.n && p.solvable[t + 1]) dirty[t + 1] = 1;
        for (std::size_t pk : p.pinsOf[t]) {
          const Pin& pin = p.pins[pk];
          dirty[pin.pinned] = dirty[pin.source] = 1;
        }
      }
      ++result.report.sweeps;
      const std::vector<JointAngles> oldRefs = p.postureRef;
      const std::vector<double> oldSwivels = p.swivelRef_rad;
      updatePostureReferences(p, theta);
      for (std::size_t t = 0; t < p.n; ++t)
        if (p.hasRef[t])
          for (int i = 0; i < 4; ++i)
            if (std::fabs(p.postureRef[t][i] - oldRefs[t][i]) > 1e-9 ||
                std::fabs(p.swivelRef_rad[t] - oldSwivels[t]) > 1e-9)
              dirty[t] = 1;
      const double next = objective(p, theta).total();
      const bool converged =
          std::fabs(cost - next) <= p.settings.sweepRelativeTolerance * std::fabs(cost);
      cost = next;
      if (!any || converged) break;
    }
  };
  sweeps(p.settings.maxSweeps);

  // Where neighbours were too far apart for (2c) (a movement faster than a strict limit
  // over many samples), sweeps cannot make the trajectory feasible: a forward pass bounding
  // each violating sample by its predecessor does (the per-frame method), then two sweeps
  // improve it again without leaving the feasible set.
  auto violates = [&](std::size_t t) {
    if (t == 0 || !p.solvable[t] || !p.solvable[t - 1]) return false;
    for (int i = 0; i < 4; ++i)
      if (std::fabs(theta[t][i] - theta[t - 1][i]) > p.maxStep_rad(t) + 1e-12) return true;
    return false;
  };
  bool repaired = false;
  for (std::size_t t = 1; t < p.n; ++t)
    if (violates(t)) {
      solver.solveSample(t, IkSolver::kCausalBoxed, theta[t]);
      dirty[t] = 1;
      if (t + 1 < p.n && p.solvable[t + 1]) dirty[t + 1] = 1;
      repaired = true;
    }
  if (repaired) sweeps(2);

  // Pass 3: windows where (2c) is active or (2b) is close to its limit.
  std::vector<char> mark(p.n, 0), torqueNear(p.n, 0);
  for (std::size_t t = 1; t < p.n; ++t) {
    if (!p.solvable[t] || !p.solvable[t - 1]) continue;
    for (int i = 0; i < 4; ++i)
      if (std::fabs(theta[t][i] - theta[t - 1][i]) >= p.maxStep_rad(t) * (1 - 1e-3))
        mark[t] = mark[t - 1] = 1;
  }
  if (p.settings.enforceTorqueLimit)
    for (std::size_t t = 1; t + 1 < p.n; ++t) {
      if (!p.hasTorque(t)) continue;
      const JointAngles tau = torqueAt(p, theta, t);
      double worst = 0;
      for (double v : tau) worst = std::max(worst, std::fabs(v));
      if (worst > 0.5 * p.settings.maxJointTorque_Nm) torqueNear[t] = 1;
      if (worst > 0.9 * p.settings.maxJointTorque_Nm) mark[t - 1] = mark[t] = mark[t + 1] = 1;
    }
  const std::size_t window = static_cast<std::size_t>(p.settings.refinementWindowSamples);
  const std::size_t stride = std::max<std::size_t>(1, window / 2);
  for (std::size_t t = 0; p.settings.refineWindows && t < p.n;) {
    if (t % 256 == 0) report(progress, 0.8 + 0.2 * t / p.n);
    if (!mark[t]) {
      ++t;
      continue;
    }
    // Region: marked samples closer than 4 apart, widened by 2, inside one solvable run.
    std::size_t a = t, b = t + 1;
    while (b < p.n && p.solvable[b] &&
           (mark[b] || (b + 3 < p.n && (mark[b + 1] || mark[b + 2] || mark[b + 3]))))
      ++b;
    for (int k = 0; k < 2 && a > 0 && p.solvable[a - 1]; ++k) --a;
    for (int k = 0; k < 2 && b < p.n && p.solvable[b]; ++k) ++b;
    bool torqueHere = false;
    for (std::size_t u = a; u < b; ++u) torqueHere = torqueHere || torqueNear[u];
    for (std::size_t start = a; start < b; start += stride) {
      const std::size_t count = std::min(window, b - start);
      result.report.windows.push_back(
          solver.solveWindow(start, count, torqueHere, p.settings.maxIterationsPerWindow, 1e-7));
      if (start + count >= b) break;
    }
    t = b;
  }
}

// θ3 moves no marker where the elbow is straight: the causal pass carried it forward from
// wherever it was (from an arbitrary seed at the start of a run). The passes start from θ3
// interpolated in time between the samples around each such span (held at a run's ends), so
// that the regularity does not pull the bent samples beside it towards a value no marker
// supports.
void bridgeUnobservableRotation(const Problem& p, std::vector<JointAngles>& theta) {
  auto straight = [&](std::size_t t) {
    return p.solvable[t] && theta[t][3] < p.settings.rotationUnobservableElbow_rad;
  };
  for (std::size_t t = 0; t < p.n;) {
    if (!straight(t)) {
      ++t;
      continue;
    }
    std::size_t end = t;
    while (end < p.n && straight(end)) ++end;
    const bool before = t > 0 && p.solvable[t - 1], after = end < p.n && p.solvable[end];
    for (std::size_t u = t; u < end && (before || after); ++u) {
      if (!before || !after) {
        theta[u][2] = before ? theta[t - 1][2] : theta[end][2];
        continue;
      }
      const double w = (p.time_s[u] - p.time_s[t - 1]) / (p.time_s[end] - p.time_s[t - 1]);
      theta[u][2] = theta[t - 1][2] + w * (theta[end][2] - theta[t - 1][2]);
    }
    t = end;
  }
}

// Where (2c) is active over 3 or more consecutive samples and holds a seen marker farther
// from the model than the per-sample fit does by more than kAgreement_m and 3 times the
// median of that excess where (2c) is inactive (what the regularity alone does to noise),
// the limit makes the estimate disagree with the markers. Returns the number of such samples;
// `needed` gets the fastest observable joint speed of the fit around them (rad/s).
constexpr double kAgreement_m = 0.005;
std::size_t disagreements(const Problem& p, const std::vector<JointAngles>& theta,
                          const std::vector<JointAngles>& fit, double& needed) {
  auto limited = [&](std::size_t u) {
    if (u == 0 || u >= p.n || !p.solvable[u] || !p.solvable[u - 1]) return false;
    for (int i = 0; i < 4; ++i)
      if (std::fabs(theta[u][i] - theta[u - 1][i]) >= p.maxStep_rad(u) * (1 - 1e-3)) return true;
    return false;
  };
  std::vector<double> excess(p.n, kNaN), free;
  for (std::size_t t = 0; t < p.n; ++t) {
    if (!p.solvable[t] || !std::isfinite(theta[t][0]) || !std::isfinite(fit[t][0])) continue;
    excess[t] = markerMisfit(p, t, theta[t]) - markerMisfit(p, t, fit[t]);
    if (!limited(t) && !limited(t + 1)) free.push_back(excess[t]);
  }
  double tolerance = kAgreement_m;
  if (!free.empty()) {
    std::nth_element(free.begin(), free.begin() + free.size() / 2, free.end());
    tolerance = std::max(tolerance, 3 * free[free.size() / 2]);
  }
  // Noise makes (2c) bind at isolated samples; a movement faster than the limit holds the
  // estimate away over runs of them.
  auto disagrees = [&](std::size_t t) {
    return t < p.n && excess[t] > tolerance && (limited(t) || limited(t + 1));
  };
  needed = 0.0;
  std::size_t count = 0;
  for (std::size_t t = 0; t < p.n; ++t) {
    if (!disagrees(t)) continue;
    const bool inRun = (t >= 2 && disagrees(t - 2) && disagrees(t - 1)) ||
                       (t >= 1 && disagrees(t - 1) && disagrees(t + 1)) ||
                       (disagrees(t + 1) && disagrees(t + 2));
    if (!inRun) continue;
    ++count;
    for (std::size_t u : {t, t + 1}) {
      if (u == 0 || u >= p.n || !p.solvable[u] || !p.solvable[u - 1]) continue;
      for (int i = 0; i < 4; ++i)
        if (jointObservable(p.settings, fit[u], i))
          needed = std::max(needed,
                            std::fabs(fit[u][i] - fit[u - 1][i]) / (p.time_s[u] - p.time_s[u - 1]));
    }
  }
  return count;
}

}  // namespace

IkResult solveIk(const IkInput& input, const IkSettings& settings, const IkProgress& progress) {
  Problem p = prepareProblem(input, settings);
  IkResult result;
  const std::size_t n = p.n;
  std::vector<JointAngles> theta(n, JointAngles{kNaN, kNaN, kNaN, kNaN});
  std::vector<IkStatus> status(n, IkStatus::NotSolved);
  IkSolver solver(p, theta, status, result.report);

  // Pass 1: causal per-sample fit; occluded samples regularised towards θ_oc (cost 3), the
  // estimate just before the occlusion, pinned (4a) at its first sample.
  std::vector<std::size_t> occlusionBefore(n, kNone);
  for (const IkOcclusion& oc : p.occlusions)
    if (oc.marker != IkOcclusion::Marker::Shoulder && oc.first > 0)
      for (std::size_t t = oc.first; t < oc.first + oc.count; ++t)
        occlusionBefore[t] = oc.first - 1;
  for (std::size_t t = 0; t < n; ++t) {
    if (t % 512 == 0) report(progress, 0.3 * t / n);
    if (!p.solvable[t]) continue;
    const std::size_t before = occlusionBefore[t];
    if (before != kNone && std::isfinite(theta[before][0])) {
      p.postureRef[t] = theta[before];
      p.hasRef[t] = 1;
      if ((p.flags[t] & kElbowMissing) && !isMissing(p.handRel_m[t])) {
        const ArmPoints pb = forwardKinematics(theta[before], p.settings.lengths, p.settings.side);
        p.swivelRef_rad[t] = swivelAngle(pb.elbow, pb.hand);
      }
    }
    if (t > 0 && p.solvable[t - 1])
      solver.solveSample(t, IkSolver::kCausal, theta[t - 1]);
    else
      seedAndSolve(solver, p, theta, t);
  }
  updatePostureReferences(p, theta);
  // The causal pass held occluded samples near θ_oc; re-solve them (still without the (2c)
  // box) from θref, which also knows the estimate after the occlusion. Sweeps alone would need
  // O(L²) passes to carry the end pin (4b) back through an occlusion of L samples.
  for (std::size_t t = 0; t < n; ++t)
    if (p.hasRef[t]) solver.solveSample(t, IkSolver::kAlone, p.postureRef[t]);

  // Constraint (2c) is decided from what the markers show: the limit is raised above the
  // fastest observable movement of the per-sample fit, and again wherever it still holds the
  // estimate away from the markers (the passes then re-run from the fit). Only
  // raiseVelocityLimitWhenExceeded = false keeps the configured limit whatever the data.
  IkReport& rep = result.report;
  const std::vector<JointAngles> fit = theta;
  const ObservedSpeed fastest = fastestObservedMovement(p, fit);
  rep.fastestEstimatedVelocity_radps = fastest.speed_radps;
  rep.fastestObservedJoint = fastest.joint;
  if (fastest.sample != kNone) rep.fastestObservedTime_s = p.time_s[fastest.sample];
  const bool mayRaise = settings.raiseVelocityLimitWhenExceeded;
  auto roundedUp = [](double v) { return std::ceil(v / deg2rad(5)) * deg2rad(5); };
  constexpr double kMargin = 1.1;
  if (mayRaise && kMargin * fastest.speed_radps > p.velocityLimit_radps) {
    p.velocityLimit_radps = roundedUp(kMargin * fastest.speed_radps);
    rep.velocityLimitReason = IkVelocityLimitReason::ObservedMovement;
  }
  bridgeUnobservableRotation(p, theta);
  const std::vector<JointAngles> start = theta;
  constrainedPasses(solver, p, theta, result, progress);
  double needed = 0.0;
  rep.constraintDisagreementSamples = disagreements(p, theta, fit, needed);
  for (int round = 0; mayRaise && rep.constraintDisagreementSamples > 0 && round < 3; ++round) {
    p.velocityLimit_radps = roundedUp(std::max(1.5 * p.velocityLimit_radps, kMargin * needed));
    rep.velocityLimitReason = IkVelocityLimitReason::MarkerAgreement;
    theta = start;
    updatePostureReferences(p, theta);
    constrainedPasses(solver, p, theta, result, progress);
    rep.constraintDisagreementSamples = disagreements(p, theta, fit, needed);
  }
  rep.velocityLimitRaised = rep.velocityLimitReason != IkVelocityLimitReason::Configured;
  rep.velocityLimitUsed_radps = p.velocityLimit_radps;
  report(progress, 1.0);
  finalizeResult(p, theta, status, result);
  return result;
}

IkResult solveIkWholeTrajectory(const IkInput& input, const IkSettings& settings,
                                const std::vector<JointAngles>& start) {
  IkResult result;
  Problem p = prepareProblem(input, settings);
  std::vector<JointAngles> theta = start;
  if (theta.empty()) {
    const IkResult seed = solveIk(input, settings);
    theta.reserve(p.n);
    for (const IkSample& s : seed.samples) theta.push_back(s.theta_rad);
    p.velocityLimit_radps = seed.report.velocityLimitUsed_radps;
  }
  if (theta.size() != p.n)
    throw std::invalid_argument("solveIkWholeTrajectory: start has the wrong length");
  result.report.velocityLimitUsed_radps = p.velocityLimit_radps;
  for (std::size_t t = 0; t < p.n; ++t)
    if (!std::isfinite(theta[t][0])) p.solvable[t] = 0;
  updatePostureReferences(p, theta);
  std::vector<IkStatus> status(p.n, IkStatus::NotSolved);
  IkSolver solver(p, theta, status, result.report);
  // One SLSQP over every run of solvable samples (the paper's formulation).
  for (std::size_t t = 0; t < p.n;) {
    if (!p.solvable[t]) {
      ++t;
      continue;
    }
    std::size_t end = t;
    while (end < p.n && p.solvable[end]) ++end;
    result.report.windows.push_back(solver.solveWindow(
        t, end - t, settings.enforceTorqueLimit, 100 * settings.maxIterationsPerWindow, 1e-10));
    t = end;
  }
  finalizeResult(p, theta, status, result);
  return result;
}

}  // namespace armcap::algo
