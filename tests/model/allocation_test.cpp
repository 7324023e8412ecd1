// The IK's inner loop must not touch the heap: counts operator new calls around FK and dynamics.
#include <armcap/algo/arm_model.h>
#include <armcap/algo/dynamics.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<long> gAllocations{0};
}  // namespace

// Replacing the global allocation functions counts every heap allocation of this binary.
void* operator new(std::size_t size) {
  ++gAllocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace armcap::algo {
namespace {

TEST(HotPaths, ForwardKinematicsAndDynamicsDoNotAllocate) {
  const ArmInertia inertia = armInertiaFromAnthropometry({}, {});
  double sink = 0.0;
  const long before = gAllocations.load();
  for (int i = 0; i < 1000; ++i) {
    const JointAngles q{0.001 * i, 0.3, -0.2, 1.0};
    ArmJacobians j;
    sink += forwardKinematics(q, inertia.lengths, Side::Right).hand.x;
    sink += forwardKinematics(q, inertia.lengths, Side::Left, j).elbow.y + j.hand[3];
    sink += inverseDynamics(inertia, q, {0.1, 0.2, 0.3, 0.4}, {1, 2, 3, 4}, Side::Right)[0];
    sink += gravityTorques(inertia, q, Side::Right)[1];
    TorqueDerivatives d;
    sink += inverseDynamics(inertia, q, {0.1, 0.2, 0.3, 0.4}, {1, 2, 3, 4}, Side::Left, d)[2];
    sink += massMatrix(inertia, q, Side::Right)[5];
  }
  EXPECT_EQ(gAllocations.load() - before, 0);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace armcap::algo
