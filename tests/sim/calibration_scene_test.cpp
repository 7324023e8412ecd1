// The simulator's calibration capture (algo/calibration.md): the board it renders is the
// spec's (ids, 70 mm, 14 mm gaps, frame S), standing where and how the placement says, with
// depth over the card; the camera's turn and roll mean what their options say; the bad cases
// (no sheet, flat, two, a cushion, the bottom row out of view, a person walking through)
// look as they should. Geometry is taken from the spec's numbers here, not from the code's.
#include <armcap/daemon/camera_factory.h>
#include <armcap/daemon/sim_protocol_scene.h>
#include <armcap/hal/camera_sim.h>

#include <gtest/gtest.h>
#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <vector>

#include <unistd.h>

namespace {

using namespace armcap;

constexpr double kDeg = 3.141592653589793 / 180;

struct Detections {
  std::vector<int> ids;
  std::vector<std::vector<cv::Point2f>> corners;
  int count(int id) const { return static_cast<int>(std::count(ids.begin(), ids.end(), id)); }
};

Detections detect(const hal::Frame& f) {
  static const cv::Ptr<cv::aruco::Dictionary> dictionary =
      cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  static const cv::Ptr<cv::aruco::DetectorParameters> params = [] {
    auto p = cv::aruco::DetectorParameters::create();
    p->minMarkerPerimeterRate = 0.02;
    p->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
    p->cornerRefinementWinSize = 2;
    return p;
  }();
  cv::Mat bgr(f.height, f.width, CV_8UC3, const_cast<uint8_t*>(f.colorBgr.data())), gray;
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  Detections d;
  cv::aruco::detectMarkers(gray, dictionary, d.corners, d.ids, params);
  return d;
}

cv::Matx33d matrix(const algo::Mat3& m) {
  return {m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]};
}

double angleBetween_deg(cv::Vec3d a, cv::Vec3d b) {
  return std::acos(std::clamp(a.dot(b) / cv::norm(a) / cv::norm(b), -1.0, 1.0)) / kDeg;
}

double rotationAngle_deg(const cv::Matx33d& a, const cv::Matx33d& b) {
  const cv::Matx33d d = a.t() * b;
  return std::acos(std::clamp((d(0, 0) + d(1, 1) + d(2, 2) - 1) / 2, -1.0, 1.0)) / kDeg;
}

// Marker id's corner k (OpenCV order: top-left, top-right, bottom-right, bottom-left) in
// board frame S from algo/calibration.md's table: 70 mm squares, 14 mm gaps, ids 10..15 row-wise.
cv::Point3f boardCorner(int id, int k) {
  const int index = id - 10;
  const double x = (index % 2) * 0.084, y = (index / 2) * 0.084;
  const double dx[4] = {0, 0.070, 0.070, 0}, dy[4] = {0, 0, 0.070, 0.070};
  return {float(x + dx[k]), float(y + dy[k]), 0.0f};
}

cv::Point2d project(cv::Vec3d p, const hal::Intrinsics& k) {
  return {k.fx * p[0] / p[2] + k.cx, k.fy * p[1] / p[2] + k.cy};
}

// Where board point (x, y) of sheet lands in the camera frame according to the truth.
cv::Vec3d inCamera(const daemon::SimSheetTruth& sheet, double x, double y) {
  const cv::Vec3d o(sheet.boardOrigin.x, sheet.boardOrigin.y, sheet.boardOrigin.z);
  return o + matrix(sheet.cameraFromBoard) * cv::Vec3d(x, y, 0);
}

daemon::ProtocolSceneSettings calibration(algo::Side side = algo::Side::Right) {
  daemon::ProtocolSceneSettings s;
  s.side = side;
  s.mounting.tilt_deg = 18;
  s.calibration = daemon::SimCalibrationSettings{};
  return s;
}

hal::Frame render(const daemon::ProtocolScene& scene, const hal::SimEffects& effects,
                  double time_s = 0.5, uint64_t seed = 3) {
  hal::SimRenderer renderer(hal::Intrinsics{}, effects, seed);
  hal::Frame f;
  renderer.render(scene, 0, time_s, f);
  return f;
}

// Board pose from the 24 detected corners (solvePnP, no distortion): p_C = R p_S + t.
bool boardPose(const Detections& d, cv::Matx33d& r, cv::Vec3d& t) {
  std::vector<cv::Point3f> object;
  std::vector<cv::Point2f> image;
  for (size_t i = 0; i < d.ids.size(); ++i) {
    if (d.ids[i] < 10 || d.ids[i] > 15) continue;
    for (int k = 0; k < 4; ++k) {
      object.push_back(boardCorner(d.ids[i], k));
      image.push_back(d.corners[i][k]);
    }
  }
  if (object.size() < 12) return false;
  const hal::Intrinsics k;
  const cv::Matx33d camera(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
  cv::Vec3d rvec;
  if (!cv::solvePnP(object, image, camera, cv::noArray(), rvec, t)) return false;
  cv::Rodrigues(rvec, r);
  return true;
}

// Least-squares plane through the camera-frame points of depth pixels inside the board's
// outline (the truth's, shrunk by 5 mm): its unit normal towards the camera.
cv::Vec3d boardPlaneNormal(const hal::Frame& f, const daemon::SimSheetTruth& sheet, int& points) {
  const hal::Intrinsics k;
  const cv::Matx33d r = matrix(sheet.cameraFromBoard);
  const cv::Vec3d o(sheet.boardOrigin.x, sheet.boardOrigin.y, sheet.boardOrigin.z);
  cv::Matx33d scatter = cv::Matx33d::zeros();
  cv::Vec3d sum(0, 0, 0);
  std::vector<cv::Vec3d> p;
  for (int v = 0; v < f.height; ++v) {
    for (int u = 0; u < f.width; ++u) {
      const uint16_t d = f.depth[static_cast<size_t>(v) * f.width + u];
      if (d == 0) continue;
      const double z = d / 1000.0;
      const cv::Vec3d q((u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z);
      const cv::Vec3d s = r.t() * (q - o);  // in S
      if (s[0] < 0.005 || s[0] > 0.149 || s[1] < 0.005 || s[1] > 0.233 || std::abs(s[2]) > 0.05)
        continue;
      p.push_back(q);
      sum += q;
    }
  }
  points = static_cast<int>(p.size());
  const cv::Vec3d mean = sum * (1.0 / std::max<size_t>(1, p.size()));
  for (const cv::Vec3d& q : p) scatter += (q - mean) * (q - mean).t();
  cv::Mat values, vectors;
  cv::eigen(cv::Mat(scatter), values, vectors);
  cv::Vec3d n(vectors.at<double>(2, 0), vectors.at<double>(2, 1), vectors.at<double>(2, 2));
  if (n.dot(mean) > 0) n = -n;
  return n;
}

TEST(CalibrationScene, BoardIsTheSpecsWhereTheTruthSaysOnBothSides) {
  for (algo::Side side : {algo::Side::Right, algo::Side::Left}) {
    const daemon::ProtocolScene scene(calibration(side));
    ASSERT_EQ(scene.sheets().size(), 1u);
    const daemon::SimSheetTruth& truth = scene.sheets()[0];
    const hal::Frame f = render(scene, hal::SimEffects::ideal());
    const Detections d = detect(f);
    for (int id = 10; id <= 15; ++id) EXPECT_EQ(d.count(id), 1) << "id " << id;
    EXPECT_EQ(d.ids.size(), 6u);
    // Each detected corner lands where the truth puts the spec's corner (ArUco's corners
    // sit up to ~0.8 px inside the outline at this size: algo/calibration.md).
    double worst_px = 0, side_px = 0;
    for (size_t i = 0; i < d.ids.size(); ++i) {
      for (int k = 0; k < 4; ++k) {
        const cv::Point3f c = boardCorner(d.ids[i], k);
        const cv::Point2d p = project(inCamera(truth, c.x, c.y), hal::Intrinsics{});
        worst_px = std::max(worst_px, cv::norm(p - cv::Point2d(d.corners[i][k])));
        side_px += cv::norm(d.corners[i][k] - d.corners[i][(k + 1) % 4]) / 24;
      }
    }
    std::printf("%s: worst corner %.2f px from the truth, markers %.1f px wide at %.2f m\n",
                side == algo::Side::Right ? "right" : "left", worst_px, side_px,
                truth.boardOrigin.z);
    EXPECT_LT(worst_px, 1.2);
    EXPECT_GT(side_px, 18);  // algo/calibration.md: 19-23 px at 1.6-2 m
    EXPECT_LT(side_px, 24);
    // The spec's R_BC = R_BS R_SC, R_BS = diag(1,-1,-1) (right) / diag(-1,-1,1) (left),
    // gives the camera's mounting back from the square-placed sheet, to the PnP's accuracy.
    cv::Matx33d r;
    cv::Vec3d t;
    ASSERT_TRUE(boardPose(d, r, t));
    const cv::Matx33d bodyFromBoard = side == algo::Side::Right
                                          ? cv::Matx33d(1, 0, 0, 0, -1, 0, 0, 0, -1)
                                          : cv::Matx33d(-1, 0, 0, 0, -1, 0, 0, 0, 1);
    const double error_deg =
        rotationAngle_deg(bodyFromBoard * r.t(), matrix(*scene.bodyFromCamera()));
    std::printf(
        "  mounting from the corners' pose: %.2f deg off, board origin %.1f mm off\n", error_deg,
        1000 *
            cv::norm(t - cv::Vec3d(truth.boardOrigin.x, truth.boardOrigin.y, truth.boardOrigin.z)));
    EXPECT_LT(error_deg, 4.0);
    // The board sits on the seat, centred across it at the hip: its bottom edge 45 mm above
    // the seat (A4 page, board 14 mm below its top), the middle of the board over the hip.
    const cv::Matx33d rbc = matrix(*scene.bodyFromCamera());
    const algo::Vec3 c = scene.cameraCentreInBody();
    const cv::Vec3d bottomMiddle = rbc * inCamera(truth, 0.077, 0.238) + cv::Vec3d(c.x, c.y, c.z);
    EXPECT_NEAR(bottomMiddle[0], 0.0, 1e-9);
    EXPECT_NEAR(bottomMiddle[1], -scene.subject().shoulderAboveSeat_m + 0.045, 1e-9);
    EXPECT_NEAR(std::abs(bottomMiddle[2]), 0.5 * scene.subject().shoulderWidth_m, 1e-9);
  }
}

TEST(CalibrationScene, DepthOverTheCardGivesThePlacedSheetsNormal) {
  // yaw 4 deg, lean 1 deg: the printed face's normal in B is Ry(yaw) Rx(-lean) (0, 0, 1) for
  // a right arm = (sin yaw cos lean, sin lean, cos yaw cos lean).
  daemon::ProtocolSceneSettings s = calibration();
  s.mounting.turn_deg = 6;
  s.mounting.roll_deg = 2;
  s.calibration->sheets[0].yaw_deg = 4;
  s.calibration->sheets[0].lean_deg = 1;
  const daemon::ProtocolScene scene(s);
  const cv::Vec3d expected(std::sin(4 * kDeg) * std::cos(1 * kDeg), std::sin(1 * kDeg),
                           std::cos(4 * kDeg) * std::cos(1 * kDeg));
  int points = 0;
  const hal::Frame exact = render(scene, hal::SimEffects::ideal());
  const cv::Vec3d n = boardPlaneNormal(exact, scene.sheets()[0], points);
  EXPECT_LT(angleBetween_deg(matrix(*scene.bodyFromCamera()) * n, expected), 0.05);
  EXPECT_GT(points, 2500);  // algo/calibration.md: some 3,500 points at 1.5 m
  // Every Kinect flaw on (noise, 1/8 px disparity steps, dropouts): a few frames' planes.
  double sum = 0;
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    const hal::Frame f = render(scene, hal::SimEffects{}, 0.5, seed);
    const cv::Vec3d nB =
        matrix(*scene.bodyFromCamera()) * boardPlaneNormal(f, scene.sheets()[0], points);
    const double error = angleBetween_deg(nB, expected);
    std::printf("Kinect depth, seed %d: plane of %d points, normal %.2f deg from the sheet's\n",
                int(seed), points, error);
    sum += error;
    EXPECT_GT(points, 2000);
  }
  EXPECT_LT(sum / 4, 2.0);
}

TEST(CalibrationScene, TurnAndRollMeanWhatTheySay) {
  // With tilt t, turn a, roll r (right arm), R_BC = Ry(-a) diag(1,-1,-1) Rx(t) Rz(r): the
  // optical axis in B is (sin a cos t, sin t, -cos a cos t) and the image's x axis (where the
  // subject faces) dips by sin r cos t (the roll is about the tilted axis).
  daemon::ProtocolSceneSettings s = calibration();
  s.mounting.tilt_deg = 20;
  s.mounting.turn_deg = 8;
  s.mounting.roll_deg = 3;
  const daemon::ProtocolScene scene(s);
  const cv::Matx33d r = matrix(*scene.bodyFromCamera());
  const cv::Vec3d axis = r * cv::Vec3d(0, 0, 1), x = r * cv::Vec3d(1, 0, 0);
  EXPECT_NEAR(axis[0], std::sin(8 * kDeg) * std::cos(20 * kDeg), 1e-12);
  EXPECT_NEAR(axis[1], std::sin(20 * kDeg), 1e-12);
  EXPECT_NEAR(axis[2], -std::cos(8 * kDeg) * std::cos(20 * kDeg), 1e-12);
  EXPECT_NEAR(-x[1], std::sin(3 * kDeg) * std::cos(20 * kDeg), 1e-12);
  // The mirrored scene (left arm) with the same angles: the axis still swings forward, the
  // forward side of the image still dips.
  s.side = algo::Side::Left;
  const daemon::ProtocolScene left(s);
  const cv::Matx33d rl = matrix(*left.bodyFromCamera());
  const cv::Vec3d axisL = rl * cv::Vec3d(0, 0, 1), forwardL = rl * cv::Vec3d(-1, 0, 0);
  EXPECT_NEAR(axisL[0], axis[0], 1e-12);
  EXPECT_NEAR(axisL[1], axis[1], 1e-12);
  EXPECT_NEAR(axisL[2], -axis[2], 1e-12);
  EXPECT_NEAR(forwardL[1], x[1], 1e-12);
  // The rendered room agrees with R_BC: the wall behind the chair (normal Z of B) fitted in
  // the depth image maps to +-Z of B, and the sheet's face to +Z (square placement).
  const hal::Frame f = render(scene, hal::SimEffects::ideal());
  const hal::Intrinsics k;
  std::vector<cv::Vec3d> wall;
  const double sheetZ = scene.sheets()[0].boardOrigin.z;
  for (int v = 0; v < 200; v += 2)
    for (int u = 320; u < 640; u += 2) {
      const double z = f.depth[static_cast<size_t>(v) * 640 + u] / 1000.0;
      if (z > sheetZ + 0.3) wall.push_back({(u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z});
    }
  ASSERT_GT(wall.size(), 3000u);
  cv::Vec3d mean(0, 0, 0);
  for (const cv::Vec3d& p : wall) mean += p * (1.0 / wall.size());
  cv::Matx33d scatter = cv::Matx33d::zeros();
  for (const cv::Vec3d& p : wall) scatter += (p - mean) * (p - mean).t();
  cv::Mat values, vectors;
  cv::eigen(cv::Mat(scatter), values, vectors);
  const cv::Vec3d wallNormal =
      r * cv::Vec3d(vectors.at<double>(2, 0), vectors.at<double>(2, 1), vectors.at<double>(2, 2));
  EXPECT_LT(
      std::min(angleBetween_deg(wallNormal, {0, 0, 1}), angleBetween_deg(wallNormal, {0, 0, -1})),
      0.05);
  int points = 0;
  const cv::Vec3d sheet = r * boardPlaneNormal(f, scene.sheets()[0], points);
  EXPECT_LT(angleBetween_deg(sheet, {0, 0, 1}), 0.05);
}

TEST(CalibrationScene, BadCasesLookAsTheyShould) {
  const hal::SimEffects ideal = hal::SimEffects::ideal();
  {  // No sheet: nothing of the board in view.
    daemon::ProtocolSceneSettings s = calibration();
    s.calibration->sheets.clear();
    EXPECT_TRUE(detect(render(daemon::ProtocolScene(s), ideal)).ids.empty());
  }
  {  // Two sheets: every id twice, the second sheet 0.23 m further forward.
    daemon::ProtocolSceneSettings s = calibration();
    s.calibration->sheets.push_back(daemon::SimSheetPlacement{});
    s.calibration->sheets[1].yaw_deg = 10;
    const daemon::ProtocolScene scene(s);
    const Detections d = detect(render(scene, ideal));
    for (int id = 10; id <= 15; ++id) EXPECT_EQ(d.count(id), 2) << "id " << id;
    ASSERT_EQ(scene.sheets().size(), 2u);
    const cv::Vec3d shift =
        matrix(*scene.bodyFromCamera()) *
        (inCamera(scene.sheets()[1], 0.077, 0.238) - inCamera(scene.sheets()[0], 0.077, 0.238));
    EXPECT_NEAR(shift[0], 0.23, 1e-9);
  }
  {  // Flat on the seat: the face looks up (its normal is +Y of B).
    daemon::ProtocolSceneSettings s = calibration();
    s.calibration->sheets[0].flat = true;
    const daemon::ProtocolScene scene(s);
    const cv::Vec3d up = matrix(*scene.bodyFromCamera()) *
                         (matrix(scene.sheets()[0].cameraFromBoard) * cv::Vec3d(0, 0, -1));
    EXPECT_LT(angleBetween_deg(up, {0, 1, 0}), 1e-6);
    const Detections d = detect(render(scene, ideal));
    std::printf("flat sheet: %zu markers detected\n", d.ids.size());
  }
  {  // A cushion in front: the bottom row (14, 15) hidden, the rest seen.
    daemon::ProtocolSceneSettings s = calibration();
    s.calibration->cushion = true;
    const Detections d = detect(render(daemon::ProtocolScene(s), ideal));
    for (int id = 10; id <= 13; ++id) EXPECT_EQ(d.count(id), 1) << "id " << id;
    EXPECT_EQ(d.count(14) + d.count(15), 0);
  }
  {  // Tilted up 25 deg at pelvis height (not lowered for the tilt as the install guide
     // says): the bottom row is cut by the image's edge.
    daemon::ProtocolSceneSettings s = calibration();
    s.mounting.tilt_deg = 25;
    s.mounting.height_m = -0.288 * algo::makeSubject(s.subject, s.side).height_m;
    const daemon::ProtocolScene scene(s);
    EXPECT_GT(project(inCamera(scene.sheets()[0], 0.0, 0.238), hal::Intrinsics{}).y, 480);
    EXPECT_LT(project(inCamera(scene.sheets()[0], 0.0, 0.154), hal::Intrinsics{}).y, 480);
    const Detections d = detect(render(scene, ideal));
    for (int id = 10; id <= 13; ++id) EXPECT_EQ(d.count(id), 1) << "id " << id;
    EXPECT_EQ(d.count(14) + d.count(15), 0);
  }
  {  // A person walks through: the board is whole at the start and end, hidden mid-pass.
    daemon::ProtocolSceneSettings s = calibration();
    s.calibration->walker = true;
    s.calibration->duration_s = 2.0;
    const daemon::ProtocolScene scene(s);
    hal::SimRenderer renderer(hal::Intrinsics{}, ideal, 3);
    hal::Frame f;
    std::map<double, size_t> seen;
    int index = 0;
    for (double t : {0.1, 1.9}) {
      renderer.render(scene, index++, t, f);
      seen[t] = detect(f).ids.size();
    }
    for (double t = 0.5; t < 1.5; t += 0.05) {
      renderer.render(scene, index++, t, f);
      seen[t] = detect(f).ids.size();
    }
    EXPECT_EQ(seen[0.1], 6u);
    EXPECT_EQ(seen[1.9], 6u);
    size_t fewest = 6;
    for (const auto& [t, n] : seen) fewest = std::min(fewest, n);
    EXPECT_LT(fewest, 3u) << "the walker never hid the board";
  }
}

TEST(CalibrationScene, DaemonsSimCameraShowsTheSheetOnCommandAndMovesWhenKnocked) {
  const std::string fifo =
      (std::filesystem::temp_directory_path() / ("armcap_calib_fifo_" + std::to_string(getpid())))
          .string();
  std::filesystem::remove(fifo);
  daemon::CameraSettings settings;
  settings.backend = "sim";
  settings.realtime = false;
  settings.sim.effects = hal::SimEffects::ideal();
  settings.sim.mounting.tilt_deg = 18;
  settings.sim.publishMounting = false;
  settings.sim.calibration.sheets.front().yaw_deg = 3;
  settings.sim.controlFifo = fifo;
  auto made = daemon::makeCamera(settings);
  ASSERT_TRUE(made.isOk()) << made.status().message();
  hal::Camera& camera = *made.value();
  ASSERT_TRUE(camera.open() && camera.start());
  EXPECT_FALSE(camera.info().bodyFromCamera.has_value());  // as a live camera
  hal::Frame f;
  ASSERT_EQ(camera.read(f, 1000), hal::ReadStatus::Frame);
  const Detections session = detect(f);
  for (int id = 10; id <= 15; ++id) EXPECT_EQ(session.count(id), 0);
  auto send = [&](const std::string& line) { std::ofstream(fifo) << line << "\n"; };
  send("scene calibration");
  ASSERT_EQ(camera.read(f, 1000), hal::ReadStatus::Frame);
  const Detections sheet = detect(f);
  EXPECT_EQ(sheet.ids.size(), 6u);
  std::map<int, cv::Point2f> before;
  for (size_t i = 0; i < sheet.ids.size(); ++i) before[sheet.ids[i]] = sheet.corners[i][0];
  // Knocked 2 deg down (tilt -2): the board rises in the image by about f tan(2 deg) = 18 px.
  send("move -2 0 0");
  ASSERT_EQ(camera.read(f, 1000), hal::ReadStatus::Frame);
  const Detections knocked = detect(f);
  ASSERT_EQ(knocked.ids.size(), 6u);
  for (size_t i = 0; i < knocked.ids.size(); ++i) {
    const cv::Point2f shift = knocked.corners[i][0] - before[knocked.ids[i]];
    EXPECT_NEAR(shift.y, -18.3, 2.0) << "id " << knocked.ids[i];
    EXPECT_NEAR(shift.x, 0.0, 2.0) << "id " << knocked.ids[i];
  }
  send("scene session");
  ASSERT_EQ(camera.read(f, 1000), hal::ReadStatus::Frame);
  EXPECT_TRUE(detect(f).ids.size() <= 3u);
  camera.close();
  std::filesystem::remove(fifo);
}

}  // namespace
