// Inverse dynamics of the arm chain: recursive Newton-Euler, gravity torques, mass matrix.
#include <armcap/algo/dynamics.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace armcap::algo {

namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using RowMajor3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

Vector3d toEigen(const Vec3& v) { return {v.x, v.y, v.z}; }
Matrix3d toEigen(const Mat3& m) { return Eigen::Map<const RowMajor3>(m.data()); }
Mat3 toMat3(const Matrix3d& m) {
  Mat3 out{};
  Eigen::Map<RowMajor3>(out.data()) = m;
  return out;
}

void requirePositive(double value, const char* what) {
  if (!std::isfinite(value) || value <= 0.0) {
    throw std::invalid_argument(std::string("armInertiaFromAnthropometry: ") + what +
                                " must be finite and > 0, got " + std::to_string(value));
  }
}

// A rod-like segment of de Leva's table: centre of mass on the axis (along −Y of the
// segment frame, from the proximal end), principal radii as fractions of its length.
RigidBodyInertia segmentBody(const SegmentFractions& row, double bodyMass_kg, double length_m,
                             double comDistance_m) {
  RigidBodyInertia body;
  body.mass_kg = row.massFraction * bodyMass_kg;
  body.centreOfMass_m = {0.0, -comDistance_m, 0.0};
  const double rSag = row.radiusSagittal * length_m;       // about X (antero-posterior)
  const double rLong = row.radiusLongitudinal * length_m;  // about Y (segment axis)
  const double rTrans = row.radiusTransverse * length_m;   // about Z (medio-lateral)
  body.inertiaAboutCom_kgm2 = {body.mass_kg * rSag * rSag,    0, 0, 0,
                               body.mass_kg * rLong * rLong,  0, 0, 0,
                               body.mass_kg * rTrans * rTrans};
  return body;
}

// Two rigidly joined bodies as one: summed mass, mass-weighted centre, parallel-axis theorem.
RigidBodyInertia merge(const RigidBodyInertia& a, const RigidBodyInertia& b) {
  RigidBodyInertia out;
  out.mass_kg = a.mass_kg + b.mass_kg;
  const Vector3d ca = toEigen(a.centreOfMass_m);
  const Vector3d cb = toEigen(b.centreOfMass_m);
  const Vector3d c = (a.mass_kg * ca + b.mass_kg * cb) / out.mass_kg;
  auto shifted = [&c](const RigidBodyInertia& body, const Vector3d& cBody) {
    const Vector3d d = cBody - c;
    return Matrix3d(toEigen(body.inertiaAboutCom_kgm2) +
                    body.mass_kg * (d.squaredNorm() * Matrix3d::Identity() - d * d.transpose()));
  };
  out.centreOfMass_m = {c.x(), c.y(), c.z()};
  out.inertiaAboutCom_kgm2 = toMat3(shifted(a, ca) + shifted(b, cb));
  return out;
}

// The chain's geometry at q, in B (right-arm equations; see arm_model.cpp for the axes).
struct ChainState {
  Matrix3d upperArmRotation;  // R_sh
  Matrix3d forearmRotation;   // R_sh·Rz(θ4)
  Vector3d axis[4];           // joint axes in B
  Vector3d elbow;             // P4
};

ChainState chainState(const ArmInertia& inertia, const JointAngles& q) {
  ChainState s;
  s.upperArmRotation = toEigen(shoulderRotation(q));
  s.forearmRotation =
      s.upperArmRotation * Eigen::AngleAxisd(q[3], Vector3d::UnitZ()).toRotationMatrix();
  s.axis[0] = Vector3d::UnitZ();
  s.axis[1] = Vector3d(-std::cos(q[0]), -std::sin(q[0]), 0.0);
  s.axis[2] = s.upperArmRotation.col(1);
  s.axis[3] = s.upperArmRotation.col(2);
  s.elbow = s.upperArmRotation * Vector3d(0.0, -inertia.lengths.upperArm_m, 0.0);
  return s;
}

// Recursive Newton-Euler in the (inertial) body frame B. Gravity enters as an upward
// acceleration g·Y of the base, so every force below already includes weight.
JointAngles newtonEuler(const ArmInertia& inertia, const JointAngles& q, const JointAngles& qd,
                        const JointAngles& qdd, double gravity_mps2) {
  const ChainState s = chainState(inertia, q);

  // Outward pass: angular velocity and acceleration after each hinge. The axis of hinge i
  // is fixed in the body before it, so its rate of change is ω_{i-1} × a_i.
  Vector3d omega = Vector3d::Zero();
  Vector3d alpha = Vector3d::Zero();
  Vector3d omegaUpper, alphaUpper;
  for (int joint = 0; joint < 4; ++joint) {
    alpha += s.axis[joint] * qdd[joint] + omega.cross(s.axis[joint] * qd[joint]);
    omega += s.axis[joint] * qd[joint];
    if (joint == 2) {
      omegaUpper = omega;
      alphaUpper = alpha;
    }
  }
  const Vector3d& omegaFore = omega;
  const Vector3d& alphaFore = alpha;

  const Vector3d baseAcceleration(0.0, gravity_mps2, 0.0);
  auto accelerationOf = [](const Vector3d& originAcc, const Vector3d& w, const Vector3d& a,
                           const Vector3d& r) {
    return Vector3d(originAcc + a.cross(r) + w.cross(w.cross(r)));
  };

  const RigidBodyInertia& upper = inertia.upperArm;
  const RigidBodyInertia& fore = inertia.forearmHand;
  const Vector3d comUpper = s.upperArmRotation * toEigen(upper.centreOfMass_m);
  const Vector3d comFore = s.forearmRotation * toEigen(fore.centreOfMass_m);  // from P4
  const Vector3d elbowAcc = accelerationOf(baseAcceleration, omegaUpper, alphaUpper, s.elbow);
  const Vector3d comUpperAcc = accelerationOf(baseAcceleration, omegaUpper, alphaUpper, comUpper);
  const Vector3d comForeAcc = accelerationOf(elbowAcc, omegaFore, alphaFore, comFore);

  // Inward pass: Newton and Euler equations of each body, moments about its joint centre.
  const Matrix3d inertiaUpper =
      s.upperArmRotation * toEigen(upper.inertiaAboutCom_kgm2) * s.upperArmRotation.transpose();
  const Matrix3d inertiaFore =
      s.forearmRotation * toEigen(fore.inertiaAboutCom_kgm2) * s.forearmRotation.transpose();
  const Vector3d forceFore = fore.mass_kg * comForeAcc;
  const Vector3d momentFore = inertiaFore * alphaFore + omegaFore.cross(inertiaFore * omegaFore) +
                              comFore.cross(forceFore);  // about P4
  const Vector3d forceUpper = upper.mass_kg * comUpperAcc;
  const Vector3d momentShoulder =
      inertiaUpper * alphaUpper + omegaUpper.cross(inertiaUpper * omegaUpper) +
      comUpper.cross(forceUpper) + momentFore + s.elbow.cross(forceFore);  // about the shoulder

  // The three shoulder hinges share the shoulder centre (massless intermediate links).
  return {s.axis[0].dot(momentShoulder), s.axis[1].dot(momentShoulder),
          s.axis[2].dot(momentShoulder), s.axis[3].dot(momentFore)};
}

constexpr JointAngles kZeroJoints{0.0, 0.0, 0.0, 0.0};

}  // namespace

ArmInertia armInertiaFromAnthropometry(const BodyParameters& body, const ArmLengths& lengths) {
  requirePositive(body.height_m, "BodyParameters::height_m");
  requirePositive(body.mass_kg, "BodyParameters::mass_kg");
  requirePositive(lengths.upperArm_m, "ArmLengths::upperArm_m");
  requirePositive(lengths.forearm_m, "ArmLengths::forearm_m");

  const ArmSegmentTable& table = deLeva1996(body.sex);
  ArmInertia inertia;
  inertia.lengths = lengths;

  const double l1 = lengths.upperArm_m;
  inertia.upperArm = segmentBody(table.upperArm, body.mass_kg, l1, table.upperArm.comFraction * l1);

  // Hand centre of mass at the hand marker P5; the wrist sits that far back on the axis.
  const double handLength_m = table.hand.meanLength_m * body.height_m / table.meanStature_m;
  const double wristToHandCom_m = table.hand.comFraction * handLength_m;
  const double l2 = lengths.forearm_m;
  const double forearmLength_m = std::max(l2 - wristToHandCom_m, 0.5 * l2);
  const RigidBodyInertia forearm = segmentBody(table.forearm, body.mass_kg, forearmLength_m,
                                               table.forearm.comFraction * forearmLength_m);
  const RigidBodyInertia hand = segmentBody(table.hand, body.mass_kg, handLength_m, l2);
  inertia.forearmHand = merge(forearm, hand);
  return inertia;
}

JointAngles inverseDynamics(const ArmInertia& inertia, const JointAngles& q, const JointAngles& qd,
                            const JointAngles& qdd, Side /*side: torques are mirror-invariant*/) {
  return newtonEuler(inertia, q, qd, qdd, inertia.gravity_mps2);
}

JointAngles gravityTorques(const ArmInertia& inertia, const JointAngles& q, Side /*side*/) {
  // Γ_g = ∂V/∂q with V = Σ m g y_com: a hinge moves a point p by a_i × (p − o_i).
  const ChainState s = chainState(inertia, q);
  const Vector3d comUpper = s.upperArmRotation * toEigen(inertia.upperArm.centreOfMass_m);
  const Vector3d comFore =
      s.elbow + s.forearmRotation * toEigen(inertia.forearmHand.centreOfMass_m);
  const double weightUpper_N = inertia.upperArm.mass_kg * inertia.gravity_mps2;
  const double weightFore_N = inertia.forearmHand.mass_kg * inertia.gravity_mps2;
  JointAngles torques{};
  for (int joint = 0; joint < 3; ++joint) {
    torques[joint] = weightUpper_N * s.axis[joint].cross(comUpper).y() +
                     weightFore_N * s.axis[joint].cross(comFore).y();
  }
  torques[3] = weightFore_N * s.axis[3].cross(comFore - s.elbow).y();
  return torques;
}

std::array<double, 16> massMatrix(const ArmInertia& inertia, const JointAngles& q, Side /*side*/) {
  // Column j is Γ for qdd = e_j with no velocity and no gravity.
  std::array<double, 16> m{};
  for (int col = 0; col < 4; ++col) {
    JointAngles unit{};
    unit[col] = 1.0;
    const JointAngles column = newtonEuler(inertia, q, kZeroJoints, unit, 0.0);
    for (int row = 0; row < 4; ++row) m[4 * row + col] = column[row];
  }
  return m;
}

JointAngles inverseDynamics(const ArmInertia& inertia, const JointAngles& q, const JointAngles& qd,
                            const JointAngles& qdd, Side side, TorqueDerivatives& derivatives) {
  constexpr double kStep = 1e-6;  // rad; central differences, error ~1e-8 N·m/rad
  // Γ is quadratic in qd, so a central difference is exact for any step: take 1 rad/s,
  // which leaves only the roundoff of two torques.
  constexpr double kRateStep = 1.0;
  for (int joint = 0; joint < 4; ++joint) {
    JointAngles plus = q, minus = q;
    plus[joint] += kStep;
    minus[joint] -= kStep;
    const JointAngles up = newtonEuler(inertia, plus, qd, qdd, inertia.gravity_mps2);
    const JointAngles down = newtonEuler(inertia, minus, qd, qdd, inertia.gravity_mps2);
    JointAngles plusRate = qd, minusRate = qd;
    plusRate[joint] += kRateStep;
    minusRate[joint] -= kRateStep;
    const JointAngles upRate = newtonEuler(inertia, q, plusRate, qdd, inertia.gravity_mps2);
    const JointAngles downRate = newtonEuler(inertia, q, minusRate, qdd, inertia.gravity_mps2);
    for (int torque = 0; torque < 4; ++torque) {
      derivatives.dTorque_dq[4 * torque + joint] = (up[torque] - down[torque]) / (2.0 * kStep);
      derivatives.dTorque_dqd[4 * torque + joint] =
          (upRate[torque] - downRate[torque]) / (2.0 * kRateStep);
    }
  }
  derivatives.dTorque_dqdd = massMatrix(inertia, q, side);
  return inverseDynamics(inertia, q, qd, qdd, side);
}

}  // namespace armcap::algo
