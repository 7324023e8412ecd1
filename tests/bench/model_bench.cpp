// Speed of the arm model's hot paths (the IK calls them millions of times): prints ns/call.
#include <armcap/algo/arm_model.h>
#include <armcap/algo/dynamics.h>

#include <benchmark/benchmark.h>

namespace {

using namespace armcap::algo;

JointAngles poseFor(std::int64_t i) {
  return {0.001 * static_cast<double>(i % 1000), 0.3, -0.2, 1.0};
}

void BM_ForwardKinematics(benchmark::State& state) {
  const ArmLengths lengths;
  std::int64_t i = 0;
  for (auto _ : state)
    benchmark::DoNotOptimize(forwardKinematics(poseFor(i++), lengths, Side::Right));
}
BENCHMARK(BM_ForwardKinematics);

void BM_ForwardKinematicsWithJacobians(benchmark::State& state) {
  const ArmLengths lengths;
  ArmJacobians j;
  std::int64_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(forwardKinematics(poseFor(i++), lengths, Side::Right, j));
    benchmark::DoNotOptimize(j);
  }
}
BENCHMARK(BM_ForwardKinematicsWithJacobians);

void BM_InverseDynamics(benchmark::State& state) {
  const ArmInertia inertia = armInertiaFromAnthropometry({}, {});
  std::int64_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        inverseDynamics(inertia, poseFor(i++), {0.5, 0.2, -0.3, 1.0}, {2, 1, 0, -3}, Side::Right));
  }
}
BENCHMARK(BM_InverseDynamics);

void BM_GravityTorques(benchmark::State& state) {
  const ArmInertia inertia = armInertiaFromAnthropometry({}, {});
  std::int64_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(gravityTorques(inertia, poseFor(i++), Side::Right));
}
BENCHMARK(BM_GravityTorques);

void BM_InverseDynamicsWithDerivatives(benchmark::State& state) {
  const ArmInertia inertia = armInertiaFromAnthropometry({}, {});
  TorqueDerivatives d;
  std::int64_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(inverseDynamics(inertia, poseFor(i++), {0.5, 0.2, -0.3, 1.0},
                                             {2, 1, 0, -3}, Side::Right, d));
    benchmark::DoNotOptimize(d);
  }
}
BENCHMARK(BM_InverseDynamicsWithDerivatives);

}  // namespace

BENCHMARK_MAIN();
