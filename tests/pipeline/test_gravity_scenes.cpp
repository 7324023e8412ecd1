// Gravity from depth planes on the simulated Kinect (every depth flaw on): the paper's scene
// at the tilts of an installation, and rooms that break the simulator's own assumptions (a
// rolled camera, a seat sloping back, no horizontal surface, nothing planar at all).
#include <armcap/algo/depth_lifting.h>
#include <armcap/algo/gravity.h>
#include <armcap/daemon/camera_factory.h>
#include <armcap/daemon/mounting.h>
#include <armcap/daemon/sim_protocol_scene.h>
#include <armcap/hal/sim_scene.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

namespace armcap {
namespace {

using algo::Mat3;
using algo::Vec3;

Mat3 mul(const Mat3& a, const Mat3& b) {
  Mat3 c{};
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < 3; ++j) c[3 * r + j] += a[3 * r + k] * b[3 * k + j];
  return c;
}
Mat3 rotX(double deg) {
  const double a = algo::deg2rad(deg), c = std::cos(a), s = std::sin(a);
  return {1, 0, 0, 0, c, -s, 0, s, c};
}
Mat3 rotZ(double deg) {
  const double a = algo::deg2rad(deg), c = std::cos(a), s = std::sin(a);
  return {c, -s, 0, s, c, 0, 0, 0, 1};
}
// p_C = R^T p_W for R = R_WC (row-major), a direction.
Vec3 toCamera(const Mat3& r, const Vec3& d) {
  return {r[0] * d.x + r[3] * d.y + r[6] * d.z, r[1] * d.x + r[4] * d.y + r[7] * d.z,
          r[2] * d.x + r[5] * d.y + r[8] * d.z};
}
double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
double angle_deg(const Vec3& a, const Vec3& b) {
  const double c = dot(a, b) / std::sqrt(dot(a, a) * dot(b, b));
  return algo::rad2deg(std::acos(std::max(-1.0, std::min(1.0, c))));
}

// Renders frames of a scene at a few instants over its first seconds, every depth flaw on.
struct Rendered {
  std::vector<hal::Frame> frames;
  std::vector<algo::DepthView> views() const {
    std::vector<algo::DepthView> out;
    for (const hal::Frame& f : frames)
      out.push_back({f.width, f.height, 2 * f.width, f.depth.data(), f.depthFactor});
    return out;
  }
};
Rendered render(const hal::SimScene& scene, int images, uint64_t seed) {
  hal::SimRenderer renderer(hal::Intrinsics{}, hal::SimEffects{}, seed);
  Rendered r;
  for (int k = 0; k < images; ++k) {
    r.frames.emplace_back();
    renderer.render(scene, k, 0.1 + 0.6 * k, r.frames.back());
  }
  return r;
}
const algo::PinholeIntrinsics kIntrinsics{525, 525, 319.5, 239.5};

void print(const char* what, const algo::GravityEstimate& e, const Vec3& truth) {
  std::printf("%s: %s, error %.2f deg (tilt %.2f / true %.2f +- %.2f, roll %.2f / true %.2f +- %.2f)"
              " consistency %.2f\n  %s\n",
              what, algo::toString(e.status), angle_deg(e.down, truth), e.tilt_deg,
              algo::rad2deg(std::asin(-truth.z)), e.tiltUncertainty_deg, e.roll_deg,
              algo::rad2deg(std::asin(-truth.x)), e.rollUncertainty_deg, e.consistency,
              e.reason.c_str());
  for (const algo::GravitySurface& s : e.surfaces)
    std::printf("    %-10s %s n=(%.3f %.3f %.3f) at (%.2f %.2f %.2f) %d px in %d img, %.3f m^2, "
                "%.2fx%.2f m, rms %.1f mm, sigma %.2f, residual %.2f deg %s\n",
                algo::toString(s.kind), s.used ? "used   " : "refused", s.normal.x, s.normal.y,
                s.normal.z, s.centroid_m.x, s.centroid_m.y, s.centroid_m.z, s.inliers, s.images,
                s.area_m2, s.extent_m[0], s.extent_m[1], 1e3 * s.rms_m, s.sigma_deg,
                s.residual_deg, s.note.c_str());
}

// A room in a frame W like B (X where the patient faces, Y up, Z to the camera's side),
// origin on the floor under the seat's centre, seen by a camera 1.6 m to the side with any
// tilt and roll: R_WC = R0 Rx(tilt) Rz(roll), R0 the default mounting.
struct RoomSettings {
  double tilt_deg = 20, roll_deg = 0;
  double cameraHeight_m = 0.52;  // pelvis height of a seated adult: 0.1 m above the seat
  bool floor = true, wall = true, chair = true, person = false;
  double seatSlope_deg = 0;  // the seat and its back lean back by this much
  bool board = false;        // a 0.6 x 1.0 m board standing on the floor, facing the camera
  double wallDistance_m = 1.0;  // behind the seat's centre
};

class RoomScene final : public hal::SimScene {
 public:
  explicit RoomScene(const RoomSettings& s) {
    rotation_ = mul(mul(Mat3{1, 0, 0, 0, -1, 0, 0, 0, -1}, rotX(s.tilt_deg)), rotZ(s.roll_deg));
    centre_ = {0.15, s.cameraHeight_m, 1.6};
    const hal::SimColour grey{0.5, 0.5, 0.5}, wood{0.35, 0.22, 0.12};
    if (s.floor) still_.planes.push_back({point({0, 0, 0}), direction({0, 1, 0}), grey, 0.5});
    if (s.wall)
      still_.planes.push_back({point({0, 0, -s.wallDistance_m}), direction({0, 0, 1}), grey, 0});
    const Mat3 lean = rotZ(s.seatSlope_deg);  // front edge up, back down
    auto box = [&](Vec3 centre, Vec3 half, const Mat3& axes) {
      hal::SimBox b;
      b.centre = point(centre);
      for (int k = 0; k < 3; ++k) b.axes[k] = direction({axes[k], axes[3 + k], axes[6 + k]});
      b.halfSize_m = {half.x, half.y, half.z};
      b.colour = wood;
      still_.boxes.push_back(b);
    };
    if (s.chair) {
      box({0, 0.42, 0}, {0.23, 0.03, 0.23}, lean);
      const Vec3 back = rotate(lean, {-0.23, 0.30, 0});
      box({back.x, 0.42 + back.y, back.z}, {0.02, 0.28, 0.21}, lean);
      for (double dx : {-0.2, 0.2})
        for (double dz : {-0.2, 0.2}) box({dx, 0.2, dz}, {0.02, 0.2, 0.02}, algo::kIdentity3);
    }
    if (s.board) box({0.6, 0.5, -0.4}, {0.3, 0.5, 0.01}, algo::kIdentity3);
    if (s.person) {
      // Head, trunk, thighs of someone close to the camera: curved, nothing planar.
      hal::SimEllipsoid trunk;
      trunk.centre = point({0, 0.85, 0.9});
      trunk.semiAxes_m = {0.12, 0.3, 0.17};
      trunk.axes = {direction({1, 0, 0}), direction({0, 1, 0}), direction({0, 0, 1})};
      still_.ellipsoids.push_back(trunk);
      hal::SimEllipsoid head = trunk;
      head.centre = point({0, 1.3, 0.9});
      head.semiAxes_m = {0.1, 0.12, 0.08};
      still_.ellipsoids.push_back(head);
      still_.capsules.push_back({point({0, 0.5, 1.0}), point({0.45, 0.5, 1.0}), 0.075, grey});
    }
  }
  hal::SimSnapshot snapshotAt(double) const override { return still_; }
  double duration_s() const override { return 10; }
  // Gravity in the camera frame: R_WC^T (0, -1, 0).
  Vec3 down() const { return toCamera(rotation_, {0, -1, 0}); }

 private:
  static Vec3 rotate(const Mat3& r, const Vec3& v) {
    return {r[0] * v.x + r[1] * v.y + r[2] * v.z, r[3] * v.x + r[4] * v.y + r[5] * v.z,
            r[6] * v.x + r[7] * v.y + r[8] * v.z};
  }
  hal::SimVec3 point(const Vec3& w) const {
    const Vec3 c = toCamera(rotation_, {w.x - centre_.x, w.y - centre_.y, w.z - centre_.z});
    return {c.x, c.y, c.z};
  }
  hal::SimVec3 direction(const Vec3& w) const {
    const Vec3 c = toCamera(rotation_, w);
    return {c.x, c.y, c.z};
  }
  Mat3 rotation_{};
  Vec3 centre_;
  hal::SimSnapshot still_;
};

// Tilt and roll of the true down (the estimate's conventions), degrees.
double trueTilt_deg(const Vec3& down) { return algo::rad2deg(std::asin(-down.z)); }
double trueRoll_deg(const Vec3& down) { return algo::rad2deg(std::asin(-down.x)); }

algo::GravityEstimate estimateRoom(const RoomSettings& settings, const char* label) {
  const RoomScene scene(settings);
  const Rendered frames = render(scene, 3, 5);
  const algo::GravityEstimate e = algo::estimateGravity(frames.views(), kIntrinsics);
  print(label, e, scene.down());
  return e;
}

TEST(GravityRoom, RolledCameraWithTheFloorInViewMeasuresTiltAndRoll) {
  // Tilt 10: the floor shows beyond the chair. Roll 4 deg, which the paper's scene never has.
  RoomSettings s;
  s.tilt_deg = 10;
  s.roll_deg = 4;
  const RoomScene scene(s);
  const algo::GravityEstimate e = estimateRoom(s, "room, tilt 10, roll 4, floor in view");
  EXPECT_EQ(e.status, algo::GravityStatus::Found) << e.reason;
  EXPECT_LT(angle_deg(e.down, scene.down()), 1.0);
  EXPECT_NEAR(e.roll_deg, trueRoll_deg(scene.down()), 1.0);
  EXPECT_NEAR(e.tilt_deg, trueTilt_deg(scene.down()), 1.0);
  EXPECT_LT(e.uncertainty_deg, 2.0);
}

TEST(GravityRoom, SeatAndBackSlopingBackDoNotGiveAConfidentWrongRoll) {
  // The empty chair of a calibration, seat and back leaning back 6 deg, camera tilted 20 deg
  // at pelvis height (no floor in view) and raised to see the seat from above (0.5 m over
  // it, tilt 5 deg: the floor shows too, which pins the roll against the seat's slope).
  for (double height : {0.52, 0.95}) {
    RoomSettings s;
    s.seatSlope_deg = 6;
    s.cameraHeight_m = height;
    s.tilt_deg = height > 0.9 ? 5 : 20;
    s.roll_deg = 2;
    const RoomScene scene(s);
    char label[96];
    std::snprintf(label, sizeof label, "room, seat sloping 6 deg, camera at %.2f m", height);
    const algo::GravityEstimate e = estimateRoom(s, label);
    ASSERT_TRUE(e.found()) << e.reason;
    EXPECT_NEAR(e.tilt_deg, trueTilt_deg(scene.down()), 1.0);
    const double rollError = std::abs(e.roll_deg - trueRoll_deg(scene.down()));
    EXPECT_LE(rollError, 2 * e.rollUncertainty_deg) << "a confident wrong roll";
    if (e.rollMeasured()) {
      EXPECT_LT(rollError, 1.5);
    }
  }
}

TEST(GravityRoom, NoHorizontalSurfaceMeasuresTheTiltOnlyAndSaysSo) {
  // A wall and a board, no floor, no chair: gravity is only known to lie in their planes.
  RoomSettings s;
  s.floor = false;
  s.chair = false;
  s.board = true;
  s.tilt_deg = 15;
  s.roll_deg = 5;
  const RoomScene scene(s);
  const algo::GravityEstimate e = estimateRoom(s, "room, wall and board only, roll 5");
  EXPECT_EQ(e.status, algo::GravityStatus::TiltOnly) << e.reason;
  EXPECT_FALSE(e.rollMeasured());
  EXPECT_NEAR(e.tilt_deg, trueTilt_deg(scene.down()), 1.0);
  EXPECT_EQ(e.roll_deg, 0.0);
  EXPECT_GE(e.rollUncertainty_deg, std::abs(trueRoll_deg(scene.down())));
  EXPECT_NE(e.reason.find("roll not measured"), std::string::npos) << e.reason;
}

TEST(GravityRoom, NothingPlanarInRangeIsNotFound) {
  // A person close to the camera, the wall beyond the 4.5 m used: no plane at all.
  RoomSettings s;
  s.floor = false;
  s.chair = false;
  s.person = true;
  s.wallDistance_m = 6;
  s.tilt_deg = 0;
  const algo::GravityEstimate e = estimateRoom(s, "room, a person and no plane");
  EXPECT_EQ(e.status, algo::GravityStatus::NotFound) << e.reason;
  EXPECT_EQ(e.down.y, 1.0);
  EXPECT_NE(e.reason.find("no large horizontal or vertical surface"), std::string::npos)
      << e.reason;
}

// The paper's scene (seated subject doing the protocol, chair, floor, wall behind) at the
// tilts of an installation, the camera standing where the installer puts it for each
// (SimMounting::height_m: at shoulder height for 0, 0.15 m above the pelvis for 10); gravity
// in the camera frame is R_BC^T (0, -1, 0). Measured (4 images over 2 s, every depth flaw
// on): error 0.51 / 0.04 / 0.07 / 0.07 deg at tilt 0 / 10 / 20 / 25; at 0 the floor shows
// beyond the chair and pins the roll too, from 10 on the wall hides it (and the seat is seen
// edge-on at the image's bottom): only the wall is left and the roll is the prior's.
// The simulated camera has no roll, so the roll's 0 is right here by construction: the
// GravityRoom tests roll the camera.
TEST(GravityPaperScene, TiltIsMeasuredAtEveryInstallationTilt) {
  for (double tilt : {0.0, 10.0, 20.0, 25.0}) {
    daemon::SimCameraSettings sim;
    sim.subject = 2;
    sim.mounting.tilt_deg = tilt;
    const std::shared_ptr<daemon::ProtocolScene> scene = daemon::makeProtocolScene(sim);
    const Mat3& r = scene->rotationBodyFromCamera();
    const Vec3 truth = toCamera(r, {0, -1, 0});
    const Rendered frames = render(*scene, 4, 7);
    const algo::GravityEstimate e = algo::estimateGravity(frames.views(), kIntrinsics);
    char label[64];
    std::snprintf(label, sizeof label, "paper scene, tilt %.0f deg", tilt);
    print(label, e, truth);
    ASSERT_TRUE(e.tiltMeasured()) << label << ": " << e.reason;
    EXPECT_EQ(e.rollMeasured(), tilt == 0) << label << ": " << e.reason;
    EXPECT_LT(angle_deg(e.down, truth), 0.8) << label;
    EXPECT_NEAR(e.tilt_deg, tilt, 0.8) << label;
    EXPECT_LT(e.tiltUncertainty_deg, 1.5) << label;
  }
}

// The paper's scene with the camera also rolled 3 deg and turned 4 deg: the wall still pins
// the tilt; the roll, which no large horizontal surface shows, is reported as not measured,
// with an uncertainty that covers it (never a confident wrong roll); the turn is the yaw that
// gravity cannot see. Measured: tilt error 0.1 deg, roll reported 0 +- 8.8 deg.
TEST(GravityPaperScene, RolledAndTurnedCameraIsNotGivenAConfidentRoll) {
  daemon::SimCameraSettings sim;
  sim.subject = 2;
  sim.mounting.tilt_deg = 20;
  sim.mounting.roll_deg = 3;
  sim.mounting.turn_deg = 4;
  const std::shared_ptr<daemon::ProtocolScene> scene = daemon::makeProtocolScene(sim);
  const Vec3 truth = toCamera(scene->rotationBodyFromCamera(), {0, -1, 0});
  const algo::GravityEstimate e =
      algo::estimateGravity(render(*scene, 4, 7).views(), kIntrinsics);
  print("paper scene, tilt 20, roll 3, turn 4", e, truth);
  ASSERT_TRUE(e.tiltMeasured()) << e.reason;
  EXPECT_NEAR(e.tilt_deg, trueTilt_deg(truth), 0.8);
  EXPECT_FALSE(e.rollMeasured()) << e.reason;
  EXPECT_GE(e.rollUncertainty_deg, std::abs(e.roll_deg - trueRoll_deg(truth)));
}

// The mounting's order (chooseMounting): the camera's own (a recording's camera.json, or a
// live camera that knows it), a mounting file, gravity when found, the default; each kind
// with its own words, "mounting assumed (not calibrated)" for the default.
TEST(ChooseMounting, CameraThenGravityThenTheDefaultMountingEachWithItsKind) {
  hal::CameraInfo camera;
  camera.backend = "replay";
  daemon::GravityMeasurement gravity;
  gravity.source = "gravity (depth planes)";
  gravity.estimate.status = algo::GravityStatus::TiltOnly;
  gravity.estimate.down = toCamera(mul(algo::defaultBodyFromCamera(algo::Side::Left), rotX(18)),
                                   {0, -1, 0});
  daemon::MountingChoice m = daemon::chooseMounting(camera, std::nullopt, "", gravity, algo::Side::Left);
  EXPECT_EQ(m.kind, daemon::MountingKind::Gravity);
  EXPECT_STREQ(daemon::mountingKindName(m.kind), "gravity");
  EXPECT_EQ(m.source, "gravity (depth planes)");
  EXPECT_EQ(m.status(), "gravity only: tilt measured, roll and yaw assumed (not calibrated)");
  EXPECT_FALSE(m.calibrated());
  EXPECT_EQ(m.bodyFromCamera, algo::bodyFromCameraForGravity(gravity.estimate.down, algo::Side::Left));
  gravity.estimate.status = algo::GravityStatus::Found;
  m = daemon::chooseMounting(camera, std::nullopt, "", gravity, algo::Side::Left);
  EXPECT_EQ(m.status(), "gravity only: tilt and roll measured, yaw assumed (not calibrated)");

  gravity.estimate.status = algo::GravityStatus::NotFound;
  m = daemon::chooseMounting(camera, std::nullopt, "", gravity, algo::Side::Left);
  EXPECT_EQ(m.kind, daemon::MountingKind::Default);
  EXPECT_EQ(m.source, "default mounting (left arm)");
  EXPECT_EQ(m.status(), "mounting assumed (not calibrated)");
  EXPECT_FALSE(m.calibrated());
  EXPECT_EQ(m.bodyFromCamera, algo::defaultBodyFromCamera(algo::Side::Left));
  m = daemon::chooseMounting(camera, std::nullopt, "", std::nullopt, algo::Side::Right);
  EXPECT_EQ(m.source, "default mounting (right arm)");

  camera.bodyFromCamera = std::array<double, 9>{1, 0, 0, 0, 0, -1, 0, 1, 0};
  gravity.estimate.status = algo::GravityStatus::Found;
  m = daemon::chooseMounting(camera, std::nullopt, "", gravity, algo::Side::Right);
  EXPECT_EQ(m.kind, daemon::MountingKind::Recording);
  EXPECT_EQ(m.source, "camera.json");
  EXPECT_EQ(m.status(), "calibrated");
  EXPECT_TRUE(m.calibrated());
  EXPECT_EQ(m.bodyFromCamera, (Mat3{1, 0, 0, 0, 0, -1, 0, 1, 0}));

  // The simulator's own mounting is neither a calibration nor assumed: its own words, which
  // the box's status uses too (mountingStatusText).
  camera.backend = "sim";
  m = daemon::chooseMounting(camera, std::nullopt, "", gravity, algo::Side::Right);
  EXPECT_EQ(m.kind, daemon::MountingKind::Camera);
  EXPECT_EQ(m.source, "the camera (sim)");
  EXPECT_EQ(m.status(), "mounting given by the camera (not calibrated)");
  EXPECT_FALSE(m.calibrated());
}

}  // namespace
}  // namespace armcap
