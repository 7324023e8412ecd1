// The "camera moved" estimate (algo/camera_motion.h) on the simulated Kinect, every depth flaw
// on: the reference from a calibration capture (the empty chair, the sheet masked), then the
// camera as the session scene shows it. The truth is the scenes' own mountings (the camera
// centre stays where it is, only tilt, turn or roll change), not the simulator's "move"
// command: R_true = R_BC(reference)^T R_BC(now).
#include <armcap/algo/calibration_board.h>
#include <armcap/algo/camera_motion.h>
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

const algo::PinholeIntrinsics kIntrinsics{525, 525, 319.5, 239.5};

Mat3 transposedTimes(const Mat3& a, const Mat3& b) {  // a^T b
  Mat3 c{};
  for (int r = 0; r < 3; ++r)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) c[3 * r + j] += a[3 * k + r] * b[3 * k + j];
  return c;
}

// Angle of a^T b, degrees: how far apart two rotations are.
double angleBetween(const Mat3& a, const Mat3& b) {
  const Mat3 d = transposedTimes(a, b);
  const double c = std::max(-1.0, std::min(1.0, 0.5 * (d[0] + d[4] + d[8] - 1)));
  return algo::rad2deg(std::acos(c));
}

std::vector<algo::DepthGrid> renderGrids(const hal::SimScene& scene, int images, double start_s,
                                         double interval_s, uint64_t seed) {
  hal::SimRenderer renderer(hal::Intrinsics{}, hal::SimEffects{}, seed);
  std::vector<algo::DepthGrid> grids;
  for (int k = 0; k < images; ++k) {
    hal::Frame f;
    renderer.render(scene, k, start_s + k * interval_s, f);
    grids.push_back(algo::depthGrid({f.width, f.height, 2 * f.width, f.depth.data(), f.depthFactor},
                                    kIntrinsics));
  }
  return grids;
}

daemon::ProtocolSceneSettings sceneSettings(double tilt, double turn, double roll,
                                            bool calibration) {
  daemon::ProtocolSceneSettings s;
  s.subject = 1;
  s.mounting.tilt_deg = tilt;
  s.mounting.turn_deg = turn;
  s.mounting.roll_deg = roll;
  if (calibration) s.calibration = daemon::SimCalibrationSettings{};
  return s;
}

// The A4 page of each sheet, 3 cm wider all round, in the image (what the daemon masks from
// the sheet's measured pose; here from the truth).
std::vector<algo::ImageQuad> sheetOutlines(const daemon::ProtocolScene& scene) {
  using Board = algo::CalibrationBoard;
  std::vector<algo::ImageQuad> quads;
  const double m = 0.03;
  const double x0 = -Board::kBoardLeft_m - m, x1 = Board::kPageWidth_m - Board::kBoardLeft_m + m;
  const double y0 = -Board::kBoardTop_m - m, y1 = Board::kPageHeight_m - Board::kBoardTop_m + m;
  for (const daemon::SimSheetTruth& s : scene.sheets()) {
    algo::ImageQuad q;
    const double corners[4][2] = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
    for (int i = 0; i < 4; ++i) {
      const Mat3& r = s.cameraFromBoard;
      const double x = corners[i][0], y = corners[i][1];
      const double px = r[0] * x + r[1] * y + s.boardOrigin.x;
      const double py = r[3] * x + r[4] * y + s.boardOrigin.y;
      const double pz = r[6] * x + r[7] * y + s.boardOrigin.z;
      q[i] = {kIntrinsics.fx * px / pz + kIntrinsics.cx, kIntrinsics.fy * py / pz + kIntrinsics.cy};
    }
    quads.push_back(q);
  }
  return quads;
}

// The reference of one installation: 12 frames of its calibration capture over 3 s.
struct Installation {
  std::unique_ptr<daemon::ProtocolScene> calibration;
  algo::DepthGrid reference;
  explicit Installation(double tilt, double turn = 0, double roll = 0) {
    calibration = std::make_unique<daemon::ProtocolScene>(sceneSettings(tilt, turn, roll, true));
    reference = algo::medianGrid(renderGrids(*calibration, 12, 0.05, 0.25, 11),
                                 sheetOutlines(*calibration));
  }
};

// The installation's camera knocked to a new tilt, turn and roll about its own centre (the
// scene would otherwise stand a camera of another tilt where the installer puts that one).
daemon::ProtocolScene knocked(const Installation& at, double tilt, double turn, double roll) {
  daemon::ProtocolSceneSettings s = sceneSettings(tilt, turn, roll, false);
  s.side = at.calibration->settings().side;
  s.mounting.height_m = at.calibration->cameraCentreInBody().y;
  return daemon::ProtocolScene(s);
}

// A check as armcapd makes it: 6 consecutive frames at 30 Hz.
algo::CameraRotation check(const Installation& at, const hal::SimScene& now, double start_s = 2.0,
                           uint64_t seed = 5) {
  const algo::DepthGrid current = algo::medianGrid(renderGrids(now, 6, start_s, 1.0 / 30, seed));
  const algo::CameraRotation r = algo::estimateCameraRotation(at.reference, current);
  std::printf("  %s\n", r.reason.c_str());
  return r;
}

// A rotation between two mountings of the paper's scene, the subject in the chair now.
void expectRotation(const Installation& at, const daemon::ProtocolScene& now,
                    double tolerance_deg) {
  const Mat3 truth =
      transposedTimes(at.calibration->rotationBodyFromCamera(), now.rotationBodyFromCamera());
  const algo::CameraRotation r = check(at, now);
  ASSERT_TRUE(r.measured) << r.reason;
  const double trueAngle = angleBetween(algo::kIdentity3, truth);
  std::printf("  true %.2f deg, estimate off by %.3f deg\n", trueAngle,
              angleBetween(truth, r.referenceFromCurrent));
  EXPECT_NEAR(r.angle_deg, trueAngle, tolerance_deg);
}

// The installation the README describes (tilt 20, turn 4), the subject sitting in the chair:
// the angle of each knock that tilts or turns the camera within 0.4 deg (measured: 0.03,
// 0.04, 0.05, 0.13, 0.14). The axis is less sure (the roll about the optical axis is
// pinned only by the chair's few visible edges: up to 1.8 deg off here), and a knock that
// only rolls the camera is underestimated in this scene (3 deg read as 1.8): not asserted.
TEST(CameraMotion, KnocksOfTheInstalledCameraAreMeasured) {
  const Installation at(20, 4);
  std::printf("unmoved:\n");
  expectRotation(at, knocked(at, 20, 4, 0), 0.4);
  std::printf("tilt +5:\n");
  expectRotation(at, knocked(at, 25, 4, 0), 0.4);
  std::printf("tilt -0.5:\n");
  expectRotation(at, knocked(at, 19.5, 4, 0), 0.4);
  std::printf("turn +3:\n");
  expectRotation(at, knocked(at, 20, 7, 0), 0.4);
  std::printf("tilt -8, turn -6:\n");
  expectRotation(at, knocked(at, 12, -2, 0), 0.4);
}

// The camera level (tilt 0: the floor in view) and a left-arm installation.
TEST(CameraMotion, OtherInstallations) {
  {
    const Installation at(0);
    expectRotation(at, knocked(at, 0, 0, 0), 0.1);
    expectRotation(at, knocked(at, 5, 0, 0), 0.1);
    expectRotation(at, knocked(at, 0, 0, 3),
                   0.1);  // the floor pins roll
  }
  daemon::ProtocolSceneSettings left = sceneSettings(15, 0, 0, true);
  left.side = algo::Side::Left;
  Installation at(15);
  at.calibration = std::make_unique<daemon::ProtocolScene>(left);
  at.reference = algo::medianGrid(renderGrids(*at.calibration, 12, 0.05, 0.25, 11),
                                  sheetOutlines(*at.calibration));
  expectRotation(at, knocked(at, 15, 5, 0), 0.4);
}

// A person crossing between camera and chair during the check: the unmoved camera stays
// within 0.3 deg of unmoved at every moment of the crossing.
TEST(CameraMotion, PersonWalkingThroughIsNotAMove) {
  const Installation at(20, 4);
  daemon::ProtocolSceneSettings walking = sceneSettings(20, 4, 0, true);
  walking.calibration->sheets.clear();  // the sheet put away
  walking.calibration->walker = true;
  const daemon::ProtocolScene scene(walking);
  for (double t : {0.9, 1.2, 1.5, 1.8, 2.1}) {
    const algo::CameraRotation r = check(at, scene, t);
    if (r.measured) {
      EXPECT_LT(r.angle_deg, 0.3) << "at " << t << " s: " << r.reason;
    } else {
      EXPECT_NE(r.reason.find("agree with the reference"), std::string::npos) << r.reason;
    }
  }
}

// The chair pushed 5 cm back and turned, as between two patients: not a move.
class ChairMovedScene final : public hal::SimScene {
 public:
  explicit ChairMovedScene(const daemon::ProtocolScene& scene) : scene_(scene) {}
  hal::SimSnapshot snapshotAt(double time_s) const override {
    hal::SimSnapshot s = scene_.snapshotAt(time_s);
    // The chair is the scene's first six boxes (seat, back, four legs): shifted along the
    // wall (body X) by 5 cm.
    const algo::Mat3& r = scene_.rotationBodyFromCamera();
    const hal::SimVec3 along{r[0] * 0.05, r[1] * 0.05, r[2] * 0.05};  // row X of R_BC
    for (size_t i = 0; i < 6 && i < s.boxes.size(); ++i) {
      s.boxes[i].centre.x += along.x;
      s.boxes[i].centre.y += along.y;
      s.boxes[i].centre.z += along.z;
    }
    return s;
  }
  double duration_s() const override { return scene_.duration_s(); }

 private:
  const daemon::ProtocolScene& scene_;
};

TEST(CameraMotion, ChairMovedIsNotAMove) {
  const Installation at(20, 4);
  const daemon::ProtocolScene session(sceneSettings(20, 4, 0, false));
  const algo::CameraRotation r = check(at, ChairMovedScene(session));
  ASSERT_TRUE(r.measured) << r.reason;
  EXPECT_LT(r.angle_deg, 0.5);
}

// A view blocked by a board right in front of the lens agrees with nothing: not a move.
class RoomScene final : public hal::SimScene {
 public:
  explicit RoomScene(hal::SimSnapshot still) : still_(std::move(still)) {}
  hal::SimSnapshot snapshotAt(double) const override { return still_; }
  double duration_s() const override { return 10; }

 private:
  hal::SimSnapshot still_;
};

TEST(CameraMotion, BlockedViewSaysSo) {
  const Installation at(20, 4);
  const daemon::ProtocolScene session(sceneSettings(20, 4, 0, false));
  hal::SimSnapshot blocked = session.snapshotAt(1.0);
  hal::SimBox board;
  board.centre = {0, 0, 0.7};
  board.halfSize_m = {0.6, 0.6, 0.01};
  blocked.boxes.push_back(board);
  const algo::CameraRotation b = check(at, RoomScene(blocked));
  EXPECT_FALSE(b.measured);
  EXPECT_NE(b.reason.find("agree with the reference"), std::string::npos) << b.reason;
}

TEST(CameraMotion, BadInput) {
  EXPECT_THROW(algo::depthGrid({}, kIntrinsics), std::invalid_argument);
  EXPECT_THROW(algo::medianGrid({}), std::invalid_argument);
  algo::DepthGrid a, b;
  a.width = 4;
  a.height = 4;
  a.depth_m.assign(16, 1.0f);
  b = a;
  b.width = 2;
  b.depth_m.resize(8);
  EXPECT_THROW(algo::estimateCameraRotation(a, b), std::invalid_argument);
  const algo::CameraRotation none = algo::estimateCameraRotation(a, a);
  EXPECT_FALSE(none.measured);
  EXPECT_NE(none.reason.find("cells with depth"), std::string::npos);
  // The angle convention: R = Ry(yaw) Rx(tilt) Rz(roll) reads back.
  const Mat3 r = algo::cameraRotationFromAngles(5, 0, 0);
  EXPECT_NEAR(r[5], -std::sin(algo::deg2rad(5)), 1e-12);  // the optical axis up: y < 0
}

}  // namespace
}  // namespace armcap
