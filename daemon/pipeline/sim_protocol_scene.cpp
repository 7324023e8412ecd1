// ProtocolScene: the protocol of algo/motion put on a seated body in front of a simulated Kinect.
#include <armcap/daemon/sim_protocol_scene.h>

#include <opencv2/aruco.hpp>
#include <opencv2/core.hpp>

#include <armcap/algo/calibration_board.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace armcap::daemon {
namespace {

using algo::Mat3;
using algo::Vec3;

Vec3 add(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
Vec3 sub(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
Vec3 scale(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
Vec3 mul(const Mat3& m, Vec3 v) {
  return {m[0] * v.x + m[1] * v.y + m[2] * v.z, m[3] * v.x + m[4] * v.y + m[5] * v.z,
          m[6] * v.x + m[7] * v.y + m[8] * v.z};
}
Vec3 mulT(const Mat3& m, Vec3 v) {
  return {m[0] * v.x + m[3] * v.y + m[6] * v.z, m[1] * v.x + m[4] * v.y + m[7] * v.z,
          m[2] * v.x + m[5] * v.y + m[8] * v.z};
}
Mat3 mul(const Mat3& a, const Mat3& b) {
  Mat3 c{};
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < 3; ++j) c[3 * r + j] += a[3 * r + k] * b[3 * k + j];
  return c;
}
Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
Mat3 transpose(const Mat3& m) { return {m[0], m[3], m[6], m[1], m[4], m[7], m[2], m[5], m[8]}; }
Mat3 rotX(double a) { return {1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a)}; }
Mat3 rotY(double a) { return {std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a)}; }
Mat3 rotZ(double a) { return {std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1}; }

// Clothing and skin (linear reflectance): a short-sleeved blue shirt, dark trousers.
constexpr hal::SimColour kShirt{0.16, 0.22, 0.40};
constexpr hal::SimColour kSkin{0.62, 0.42, 0.32};
constexpr hal::SimColour kHair{0.08, 0.06, 0.05};
constexpr hal::SimColour kTrousers{0.10, 0.10, 0.13};
constexpr hal::SimColour kChair{0.35, 0.22, 0.12};
constexpr hal::SimColour kWall{0.70, 0.68, 0.62};
constexpr hal::SimColour kFloor{0.40, 0.36, 0.30};
constexpr hal::SimColour kCard{0.80, 0.80, 0.80};  // white card, as bright as the paper
constexpr hal::SimColour kCushion{0.45, 0.12, 0.10};
constexpr hal::SimColour kJacket{0.25, 0.28, 0.22};

std::vector<uint8_t> arucoCells(int id) {
  // DICT_4X4_50 with its one-cell black frame: 6 x 6 cells (hal/recording.md's markers).
  const cv::Ptr<cv::aruco::Dictionary> dictionary =
      cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  cv::Mat image;
  cv::aruco::drawMarker(dictionary, id, 6, image, 1);
  return std::vector<uint8_t>(image.datastart, image.dataend);
}

// The paper's placement (pelvis height, 1.5 m away) has the camera tilted up this much.
constexpr double kPaperTilt_deg = 15;

// Where an installer puts a camera tilted by mount.tilt_deg (README's install guide: the whole
// reach in view): at the height that keeps the protocol's reach (the shoulder, elbow and hand
// markers over the whole trajectory) where the paper's placement has it in the view, so
// that the middle of its vertical extent, as an elevation angle from the camera, sits as
// far from the optical axis as at pelvis height tilted up 15 deg. A steeper tilt lowers the
// camera, a flatter one raises it; at 15 deg it is the pelvis height itself. Right-arm body
// coordinates (the scene is mirrored for a left arm), roll neglected.
double installedCameraHeight(const algo::ProtocolTrajectory& trajectory,
                             const algo::ArmLengths& arm, const SimMounting& mount,
                             double pelvisHeight_m) {
  std::vector<Vec3> points{Vec3{0, 0, 0}};
  for (double t = 0; t <= trajectory.duration_s() + 1e-9; t += 0.05) {
    const algo::ArmPoints p =
        algo::forwardKinematics(trajectory.anglesAt(t), arm, algo::Side::Right);
    points.push_back(p.elbow);
    points.push_back(p.hand);
  }
  const double turn = algo::deg2rad(mount.turn_deg);
  const Vec3 look{std::sin(turn), 0, -std::cos(turn)};  // horizontal, towards the subject
  // Elevation of the middle of the reach's vertical extent seen from height h, radians.
  auto middle = [&](double h) {
    const Vec3 camera{mount.forward_m, h, mount.distance_m};
    double low = 10, high = -10;
    for (const Vec3& p : points) {
      const Vec3 d = sub(p, camera);
      const double e = std::atan2(d.y, d.x * look.x + d.z * look.z);
      low = std::min(low, e);
      high = std::max(high, e);
    }
    return 0.5 * (low + high);
  };
  const double target = middle(pelvisHeight_m) + algo::deg2rad(mount.tilt_deg - kPaperTilt_deg);
  if (middle(pelvisHeight_m) == target) return pelvisHeight_m;
  double below = pelvisHeight_m - 2.0, above = pelvisHeight_m + 2.0;  // middle() falls with h
  for (int i = 0; i < 60; ++i) {
    const double h = 0.5 * (below + above);
    (middle(h) > target ? below : above) = h;
  }
  return 0.5 * (below + above);
}

}  // namespace

int markerIdFromName(const std::string& name) {
  if (name == "shoulder" || name == "0") return 0;
  if (name == "elbow" || name == "1") return 1;
  if (name == "hand" || name == "2") return 2;
  return -1;
}

ProtocolScene::ProtocolScene(const ProtocolSceneSettings& settings) : settings_(settings) {
  const SimMounting& mount = settings.mounting;
  if (!(std::abs(mount.tilt_deg) <= 27))
    throw std::invalid_argument("sim scene: camera tilt must be within +-27 deg (Kinect motor)");
  if (!(std::abs(mount.turn_deg) <= 30))
    throw std::invalid_argument("sim scene: camera turn must be within +-30 deg");
  if (!(std::abs(mount.roll_deg) <= 15))
    throw std::invalid_argument("sim scene: camera roll must be within +-15 deg");
  if (!(mount.distance_m >= 0.6))
    throw std::invalid_argument("sim scene: camera distance must be at least 0.6 m");
  if (!(settings.markerSide_m > 0.005 && settings.markerSide_m < 0.5))
    throw std::invalid_argument("sim scene: marker side must be 5 mm .. 0.5 m");
  for (const SimOcclusion& o : settings.occlusions)
    if (o.markerId < 0 || o.markerId > 2 || !(o.end_s > o.start_s))
      throw std::invalid_argument("sim scene: an occlusion needs marker 0..2 and end > start");
  if (settings.calibration) {
    const SimCalibrationSettings& c = *settings.calibration;
    if (c.sheets.size() > 2)
      throw std::invalid_argument("sim scene: at most two calibration sheets");
    if (!(c.duration_s > 0 && c.duration_s <= 600))
      throw std::invalid_argument("sim scene: a calibration capture lasts 0 .. 600 s");
    for (const SimSheetPlacement& p : c.sheets)
      if (!(std::abs(p.yaw_deg) <= 30 && std::abs(p.lean_deg) <= 15 &&
            std::abs(p.forward_m) <= 0.15 && std::abs(p.lateral_m) <= 0.15))
        throw std::invalid_argument(
            "sim scene: a sheet's yaw must be within +-30 deg, its lean within +-15 deg, its "
            "offsets within +-0.15 m");
  }
  subject_ = algo::makeSubject(settings.subject, settings.side);
  trajectory_ = algo::makeProtocol(subject_, settings.protocol);
  for (int id = 0; id < 3; ++id) markerCells_[id] = arucoCells(id);

  // Camera pose: p_B = R_BC p_C + c_B (see the header for R_BC). Built in right-arm
  // coordinates; toCamera() mirrors for the left.
  const double sign = settings.side == algo::Side::Right ? 1 : -1;
  const double tilt = algo::deg2rad(mount.tilt_deg);
  const double turn = algo::deg2rad(mount.turn_deg) * sign;
  const double roll = algo::deg2rad(mount.roll_deg) * sign;
  const Mat3 rx{1, 0, 0, 0, std::cos(tilt), -std::sin(tilt), 0, std::sin(tilt), std::cos(tilt)};
  const Mat3 r0 = settings.side == algo::Side::Right ? Mat3{1, 0, 0, 0, -1, 0, 0, 0, -1}
                                                     : Mat3{-1, 0, 0, 0, -1, 0, 0, 0, 1};
  bodyFromCamera_ = mul(mul(rotY(-turn), r0), mul(rx, rotZ(roll)));
  const double h = subject_.height_m;
  const double height = std::isnan(mount.height_m)
                            ? installedCameraHeight(trajectory_, subject_.arm, mount, -0.288 * h)
                            : mount.height_m;
  cameraCentre_ = {mount.forward_m, height, sign * mount.distance_m};

  // The room: floor, wall, chair.
  hal::SimSnapshot& w = still_;
  const double midline = -0.5 * subject_.shoulderWidth_m;
  const double seatY = -subject_.shoulderAboveSeat_m;
  const double floorY = seatY - 0.45;
  w.planes.push_back({vec({0, floorY, 0}), toCameraDirection({0, 1, 0}), kFloor, 0.5});
  w.planes.push_back({vec({0, 0, midline - 0.9}), toCameraDirection({0, 0, 1}), kWall, 0.0});
  const double chairBack = -0.5 * subject_.chestDepth_m - 0.04;
  w.boxes.push_back(box({0.05, seatY - 0.03, midline}, {0.23, 0.03, 0.23}, kChair));
  w.boxes.push_back(box({chairBack - 0.02, seatY + 0.30, midline}, {0.02, 0.28, 0.21}, kChair));
  for (double dx : {-0.16, 0.26})
    for (double dz : {-0.20, 0.20})
      w.boxes.push_back(box({dx, seatY - 0.25, midline + dz}, {0.02, 0.20, 0.02}, kChair));
  if (!settings.calibration) {
    addPerson();
    return;
  }
  const SimCalibrationSettings& c = *settings.calibration;
  for (size_t i = 0; i < c.sheets.size(); ++i) addSheet(c.sheets[i], i == 0 ? 0.0 : 0.23);
  if (c.cushion) {
    // 10 cm high, 9 cm in front of the first sheet: from a camera at about the seat's
    // height (pelvis height tilted up 15 deg, a little lower tilted more) it hides most of
    // the bottom row (47..117 mm above the seat) and leaves the middle row in view.
    const double lateral = c.sheets.empty() ? 0.0 : c.sheets.front().lateral_m;
    w.boxes.push_back(
        box({0.0, seatY + 0.05, midline + lateral + 0.09}, {0.17, 0.05, 0.05}, kCushion));
  }
}

hal::SimVec3 ProtocolScene::vec(Vec3 bodyRightArm) const {
  const Vec3 c = toCamera(bodyRightArm);
  return {c.x, c.y, c.z};
}

std::array<hal::SimVec3, 3> ProtocolScene::bodyAxes() const {
  return {toCameraDirection({1, 0, 0}), toCameraDirection({0, 1, 0}), toCameraDirection({0, 0, 1})};
}

hal::SimBox ProtocolScene::box(Vec3 centre, Vec3 half, hal::SimColour colour) const {
  return {vec(centre), bodyAxes(), {half.x, half.y, half.z}, colour};
}

hal::SimEllipsoid ProtocolScene::ellipsoid(Vec3 centre, Vec3 semi, hal::SimColour colour) const {
  return {vec(centre), bodyAxes(), {semi.x, semi.y, semi.z}, colour};
}

// The seated subject but for the moving arm (snapshotAt adds it), right-arm body coordinates.
void ProtocolScene::addPerson() {
  hal::SimSnapshot& w = still_;
  const double h = subject_.height_m;
  const double midline = -0.5 * subject_.shoulderWidth_m;
  const double seatY = -subject_.shoulderAboveSeat_m;
  const double hipY = seatY + 0.05 * h;
  const double floorY = seatY - 0.45;
  const double s = h / 1.8;
  auto capsule = [&](Vec3 a, Vec3 b, double r, hal::SimColour colour) {
    return hal::SimCapsule{vec(a), vec(b), r, colour};
  };
  // Trunk, pelvis, deltoid, neck, head (with hair on the back and top).
  const double ru = subject_.upperArmRadius_m;
  w.ellipsoids.push_back(ellipsoid({-0.01, -0.27 * s, midline},
                                   {0.5 * subject_.chestDepth_m, 0.31 * s, 0.17 * s}, kShirt));
  w.ellipsoids.push_back(
      ellipsoid({0.0, hipY + 0.02, midline}, {0.12 * s, 0.11 * s, 0.18 * s}, kTrousers));
  w.ellipsoids.push_back(
      ellipsoid({0.0, -0.015, -1.1 * ru}, {1.1 * ru, 1.1 * ru, 1.1 * ru}, kShirt));
  const double headY = 0.182 * h - 0.5 * subject_.headHeight_m;
  w.ellipsoids.push_back(
      ellipsoid({-0.01, headY + 0.01, midline}, {0.10 * s, 0.12 * s, 0.08 * s}, kHair));
  w.ellipsoids.push_back(
      ellipsoid({0.012, headY - 0.005, midline}, {0.10 * s, 0.115 * s, 0.078 * s}, kSkin));
  w.capsules.push_back(
      capsule({-0.01, -0.02, midline}, {-0.01, headY - 0.08 * s, midline}, 0.055 * s, kSkin));
  // The other arm, resting: upper arm down, forearm forward on the thigh.
  const double otherZ = -subject_.shoulderWidth_m - 0.0;
  const Vec3 otherElbow{0.02, -subject_.arm.upperArm_m, otherZ + 0.03};
  w.capsules.push_back(capsule({0, -0.02, otherZ + ru}, otherElbow, ru, kShirt));
  w.capsules.push_back(
      capsule(otherElbow, {0.30 * s, hipY + 0.10, otherZ + 0.10}, subject_.forearmRadius_m, kSkin));
  // Thighs forward from the hips, shanks down to the floor.
  for (double dz : {-0.09 * s, 0.09 * s}) {
    const Vec3 hip{0.0, hipY, midline + dz};
    const Vec3 knee{subject_.thighLength_m, hipY + 0.02, midline + 1.2 * dz};
    const Vec3 ankle{subject_.thighLength_m + 0.05, floorY + 0.08, midline + 1.2 * dz};
    w.capsules.push_back(capsule(hip, knee, 0.075 * s, kTrousers));
    w.capsules.push_back(capsule(knee, ankle, 0.055 * s, kTrousers));
  }
}

// One calibration sheet on the seat. Built in B itself (not mirrored for a left arm: the
// print must not come out mirror-written), with algo/calibration.md's board frame S.
void ProtocolScene::addSheet(const SimSheetPlacement& placement, double forwardShift_m) {
  using Board = algo::CalibrationBoard;
  const bool right = settings_.side == algo::Side::Right;
  const double sign = right ? 1 : -1;  // +Z of B points to the camera for a right arm
  const double midline = -0.5 * subject_.shoulderWidth_m * sign;
  const double seatY = -subject_.shoulderAboveSeat_m;
  // R_BS: columns x_S, y_S, z_S in B. Upright: x_S along where the subject faces for a right
  // arm (against it for a left), y_S down, z_S away from the camera; then the lean about the
  // bottom edge and the yaw about the vertical.
  Mat3 bodyFromBoard;
  if (placement.flat) {
    // Face up, its top edge towards the camera: y_S = towards the camera, z_S = down.
    bodyFromBoard = right ? Mat3{1, 0, 0, 0, 0, -1, 0, 1, 0} : Mat3{-1, 0, 0, 0, 0, -1, 0, -1, 0};
  } else {
    const Mat3 upright =
        right ? Mat3{1, 0, 0, 0, -1, 0, 0, 0, -1} : Mat3{-1, 0, 0, 0, -1, 0, 0, 0, 1};
    const double lean = algo::deg2rad(placement.lean_deg) * -sign;
    const double yaw = algo::deg2rad(placement.yaw_deg) * sign;
    bodyFromBoard = mul(mul(rotY(yaw), rotX(lean)), upright);
  }
  const Vec3 xS{bodyFromBoard[0], bodyFromBoard[3], bodyFromBoard[6]};
  const Vec3 yS{bodyFromBoard[1], bodyFromBoard[4], bodyFromBoard[7]};
  const Vec3 zS{bodyFromBoard[2], bodyFromBoard[5], bodyFromBoard[8]};
  constexpr double kCardHalfThickness_m = 0.0015;
  // The page's centre on its printed face: half a page above the bottom edge on the seat,
  // or, lying flat, on the seat.
  const Vec3 onSeat{placement.forward_m + forwardShift_m, seatY,
                    midline + sign * placement.lateral_m};
  const Vec3 pageCentre =
      placement.flat ? add(onSeat, scale(-2 * kCardHalfThickness_m, zS))
                     : add(onSeat, scale(-0.5 * Board::kPageHeight_m, yS));
  const Vec3 origin =
      add(pageCentre, add(scale(Board::kBoardLeft_m - 0.5 * Board::kPageWidth_m, xS),
                          scale(Board::kBoardTop_m - 0.5 * Board::kPageHeight_m, yS)));
  auto direction = [&](Vec3 d) {
    const Vec3 c = mulT(bodyFromCamera_, d);
    return hal::SimVec3{c.x, c.y, c.z};
  };
  auto point = [&](Vec3 p) {
    const Vec3 c = bodyToCamera(p);
    return hal::SimVec3{c.x, c.y, c.z};
  };
  hal::SimBox card;
  card.centre = point(add(pageCentre, scale(kCardHalfThickness_m, zS)));
  card.axes = {direction(xS), direction(yS), direction(zS)};
  card.halfSize_m = {0.5 * Board::kPageWidth_m, 0.5 * Board::kPageHeight_m, kCardHalfThickness_m};
  card.colour = kCard;
  still_.boxes.push_back(card);
  for (int i = 0; i < Board::kMarkerCount; ++i) {
    hal::SimMarker m;
    m.id = Board::kFirstId + i;
    const double half = 0.5 * Board::kMarkerSide_m;
    m.centre = point(add(origin, add(scale(Board::left_m(i) + half, xS),
                                     scale(Board::top_m(i) + half, yS))));
    m.normal = direction(scale(-1, zS));  // the printed face looks along -z_S
    m.up = direction(scale(-1, yS));
    m.side_m = Board::kMarkerSide_m;
    m.whiteBorder_m = 0.5 * Board::kGap_m - 0.0005;  // paper white, never over a neighbour
    m.cells = arucoCells(m.id);
    still_.markers.push_back(m);
  }
  SimSheetTruth truth;
  truth.placement = placement;
  truth.cameraFromBoard = mul(transpose(bodyFromCamera_), bodyFromBoard);
  truth.boardOrigin = bodyToCamera(origin);
  sheets_.push_back(truth);
}

Vec3 ProtocolScene::toCamera(Vec3 p) const {
  if (settings_.side == algo::Side::Left) p.z = -p.z;
  return bodyToCamera(p);
}

Vec3 ProtocolScene::bodyToCamera(Vec3 p) const {
  return mulT(bodyFromCamera_, sub(p, cameraCentre_));
}

hal::SimVec3 ProtocolScene::toCameraDirection(Vec3 d) const {
  if (settings_.side == algo::Side::Left) d.z = -d.z;
  const Vec3 c = mulT(bodyFromCamera_, d);
  return {c.x, c.y, c.z};
}

double ProtocolScene::duration_s() const {
  return settings_.calibration ? settings_.calibration->duration_s : trajectory_.duration_s();
}

std::optional<std::array<double, 9>> ProtocolScene::bodyFromCamera() const {
  if (!settings_.publishMounting) return std::nullopt;
  return bodyFromCamera_;
}

SimTruth ProtocolScene::truthAt(double time_s) const {
  SimTruth t;
  t.time_s = time_s;
  t.theta = trajectory_.anglesAt(time_s);
  // Right-arm chain, mirrored by toCamera() for a left arm (algo/kinematics.md).
  const algo::ArmPoints p = algo::forwardKinematics(t.theta, subject_.arm, algo::Side::Right);
  t.shoulder = toCamera({0, 0, 0});
  t.elbow = toCamera(p.elbow);
  t.hand = toCamera(p.hand);
  for (const SimOcclusion& o : settings_.occlusions)
    if (time_s >= o.start_s && time_s <= o.end_s) t.covered[o.markerId] = true;
  return t;
}

hal::SimSnapshot ProtocolScene::snapshotAt(double time_s) const {
  hal::SimSnapshot snap = still_;
  if (settings_.calibration) {
    if (settings_.calibration->walker) addWalker(snap, time_s);
    return snap;
  }
  const algo::JointAngles theta = trajectory_.anglesAt(time_s);
  const algo::ArmPoints p = algo::forwardKinematics(theta, subject_.arm, algo::Side::Right);
  const Mat3 shoulder = algo::shoulderRotation(theta);
  const Mat3 forearm = mul(shoulder, rotZ(theta[3]));
  const Vec3 elbowAxis = mul(shoulder, Vec3{0, 0, 1});  // lateral at the zero pose
  const Vec3 humerusUp = mul(shoulder, Vec3{0, 1, 0});
  const Vec3 forearmUp = mul(forearm, Vec3{0, 1, 0});  // from the hand towards the elbow
  const double ru = subject_.upperArmRadius_m, rf = subject_.forearmRadius_m;
  // Segment surfaces pass through the markers: axes offset medially by the radius.
  const Vec3 wrist =
      add(p.elbow, scale(-(subject_.arm.forearm_m - 0.4 * subject_.handLength_m), forearmUp));
  snap.capsules.push_back(
      {vec(scale(-ru, elbowAxis)), vec(sub(p.elbow, scale(ru, elbowAxis))), ru, kShirt});
  snap.capsules.push_back({vec(sub(p.elbow, scale(rf, elbowAxis))),
                           vec(sub(wrist, scale(0.8 * rf, elbowAxis))), rf, kSkin});
  // The deltoid: a ball on the head of the humerus, tangent to the shoulder marker's plane
  // at the origin so that it never pokes through the marker.
  const double deltoid = 1.15 * ru;
  hal::SimEllipsoid shoulderBall;
  shoulderBall.centre = vec(scale(-deltoid, elbowAxis));
  shoulderBall.semiAxes_m = {deltoid, deltoid, deltoid};
  shoulderBall.colour = kShirt;
  snap.ellipsoids.push_back(shoulderBall);
  hal::SimEllipsoid hand;
  const double halfThick = 0.5 * subject_.handThickness_m;
  hand.centre = vec(
      sub(add(wrist, scale(-0.5 * subject_.handLength_m, forearmUp)), scale(halfThick, elbowAxis)));
  hand.axes = {toCameraDirection(forearmUp), toCameraDirection(elbowAxis),
               toCameraDirection(cross(forearmUp, elbowAxis))};
  hand.semiAxes_m = {0.5 * subject_.handLength_m, halfThick, 0.5 * subject_.handWidth_m};
  hand.colour = kSkin;
  snap.ellipsoids.push_back(hand);

  const SimTruth truth = truthAt(time_s);
  auto marker = [&](int id, Vec3 centre, Vec3 normal, Vec3 up) {
    hal::SimMarker m;
    m.id = id;
    m.centre = vec(centre);
    m.normal = toCameraDirection(normal);
    m.up = toCameraDirection(up);
    m.side_m = settings_.markerSide_m;
    m.whiteBorder_m = 0.16 * settings_.markerSide_m;
    m.cells = markerCells_[id];
    m.covered = truth.covered[id];
    m.coverColour = kShirt;
    return m;
  };
  // Mk3 on the top of the upper arm at the chain's origin, Mk1 on the lateral epicondyle and
  // Mk2 on the back of the hand: all three lie on the arm's lateral surface, facing along
  // the elbow axis, so they turn with the humerus (theta1..3) and Mk2 also with theta4.
  snap.markers.push_back(marker(0, {0, 0, 0}, elbowAxis, humerusUp));
  snap.markers.push_back(marker(1, p.elbow, elbowAxis, humerusUp));
  snap.markers.push_back(marker(2, p.hand, elbowAxis, forearmUp));
  return snap;
}

// A person walking between the camera and the chair, along where the subject would face, at
// 0.9 m from the camera: off to one side out of view, across the image in the middle half
// of each pass at 1.3-1.4 m/s (2 m), then off to the other side. Always the same primitives
// (the renderer compares instants element by element).
void ProtocolScene::addWalker(hal::SimSnapshot& snap, double time_s) const {
  const double pass_s = settings_.calibration->duration_s;
  const double t = std::fmod(std::max(0.0, time_s), pass_s) / pass_s;
  const double progress = std::clamp((t - 0.25) / 0.5, 0.0, 1.0);
  const double x = cameraCentre_.x - 1.0 + 2.0 * progress;
  const double z = std::abs(cameraCentre_.z) - 0.9;
  const double floorY = -subject_.shoulderAboveSeat_m - 0.45;
  const double stride = 0.35 * std::sin(progress * 2.0 * 3.141592653589793 * 3.0);  // 6 steps
  auto capsule = [&](Vec3 a, Vec3 b, double r, hal::SimColour colour) {
    return hal::SimCapsule{vec(a), vec(b), r, colour};
  };
  const Vec3 hip{x, floorY + 0.92, z};
  snap.ellipsoids.push_back(ellipsoid({x, floorY + 1.28, z}, {0.12, 0.30, 0.19}, kJacket));
  snap.ellipsoids.push_back(ellipsoid({x + 0.01, floorY + 1.68, z}, {0.10, 0.12, 0.08}, kSkin));
  for (double side : {-1.0, 1.0}) {
    const Vec3 hipJoint{x, hip.y, z + 0.09 * side};
    const Vec3 foot{x + side * stride, floorY + 0.06, z + 0.10 * side};
    snap.capsules.push_back(capsule(hipJoint, foot, 0.07, kTrousers));
    const Vec3 shoulder{x, floorY + 1.48, z + 0.21 * side};
    const Vec3 wrist{x - side * 0.6 * stride, floorY + 0.85, z + 0.25 * side};
    snap.capsules.push_back(capsule(shoulder, wrist, 0.045, kJacket));
  }
}

}  // namespace armcap::daemon
