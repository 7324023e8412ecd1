// fakenect dumps from recordings and real frames: see fakenect_dump.h.
#include "fakenect_dump.h"

#include "freenect_support.h"

#include <armcap/hal/recording.h>

#include <libfreenect.h>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace armcap::test {
namespace fs = std::filesystem;
using hal::ErrorCode;
using hal::Status;

namespace {

constexpr int kWidth = 640, kHeight = 480;
constexpr double kHostEpoch_s = 1734600000.0;  // host clock of the recording's first frame
constexpr uint32_t kFirstTicks = 0xFFFFFFFFu - 30000000u;  // 0.5 s before the 32-bit wrap

uint32_t ticksAt(double t_s) {
  return kFirstTicks + static_cast<uint32_t>(std::llround(t_s * hal::freenect::kKinectClock_Hz));
}

std::string fileName(char type, double host_s, uint32_t ticks, const char* extension) {
  char name[96];
  std::snprintf(name, sizeof name, "%c-%f-%u.%s", type, host_s, ticks, extension);
  return name;
}

Status writeFile(const fs::path& path, const std::string& header, const void* data, size_t bytes) {
  std::ofstream out(path, std::ios::binary);
  out << header;
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(bytes));
  out.close();
  if (!out) return {ErrorCode::IoError, "cannot write " + path.string()};
  return Status::ok();
}

}  // namespace

std::array<double, 3> pitched(const std::array<double, 3>& g, double pitch_deg) {
  const double a = pitch_deg * M_PI / 180;
  return {g[0], g[1] * std::cos(a) + g[2] * std::sin(a), -g[1] * std::sin(a) + g[2] * std::cos(a)};
}

std::array<double, 3> rolled(const std::array<double, 3>& g, double roll_deg) {
  const double a = roll_deg * M_PI / 180;
  return {g[0] * std::cos(a) - g[1] * std::sin(a), g[0] * std::sin(a) + g[1] * std::cos(a), g[2]};
}

hal::Result<DumpSource> sourceFromRecording(const std::string& directory) {
  auto contents = hal::openRecording(directory);
  if (!contents) return contents.status();
  DumpSource source;
  const hal::CameraInfo& camera = contents->camera;
  source.depthFactor = camera.depthFactor;
  source.fx = camera.intrinsics.fx;
  source.fy = camera.intrinsics.fy;
  source.cx = camera.intrinsics.cx;
  source.cy = camera.intrinsics.cy;
  if (camera.bodyFromCamera) {
    // Down in the body frame is -Y; p_C = R_BC^T p_B.
    const std::array<double, 9>& r = *camera.bodyFromCamera;
    source.gravity_C = {-r[3], -r[4], -r[5]};
  }
  std::vector<double> color_s, depth_s;
  for (const hal::IndexEntry& e : contents->color) color_s.push_back(e.timestamp_s);
  for (const hal::IndexEntry& e : contents->depth) depth_s.push_back(e.timestamp_s);
  for (const hal::FramePair& pair : hal::associateFrames(color_s, depth_s)) {
    DumpFrame frame;
    frame.colorTime_s = color_s[pair.color];
    frame.colorPng = (fs::path(directory) / contents->color[pair.color].path).string();
    if (pair.depth) {
      frame.depthTime_s = depth_s[*pair.depth];
      frame.depthPng = (fs::path(directory) / contents->depth[*pair.depth].path).string();
    }
    source.frames.push_back(frame);
  }
  return source;
}

DumpSource sourceFromFrame(const std::string& colorPng, const std::string& depthPng,
                           double depthFactor, int frames, double rate_Hz) {
  DumpSource source;
  source.depthFactor = depthFactor;
  for (int i = 0; i < frames; ++i) {
    // The Kinect's streams are not synchronised: depth a few milliseconds after colour.
    source.frames.push_back({i / rate_Hz, colorPng, i / rate_Hz + 0.004, depthPng});
  }
  return source;
}

Status writeFakenectDump(const DumpSource& source, const std::string& directory,
                         const DumpOptions& options) {
  const fs::path dir(directory);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (fs::exists(dir / "INDEX.txt")) return {ErrorCode::InvalidArgument, directory + " holds a dump"};
  if (source.frames.empty()) return {ErrorCode::InvalidArgument, "no frames to dump"};
  std::ofstream index(dir / "INDEX.txt");

  const hal::freenect::KinectDepthModel model;
  const hal::freenect::DepthView colorView{source.fx, source.fy, source.cx, source.cy};
  const double t0 = source.frames.front().colorTime_s;
  std::vector<uint8_t> rgb(static_cast<size_t>(kWidth) * kHeight * 3);
  std::vector<uint16_t> mm(static_cast<size_t>(kWidth) * kHeight), irMm, raw(mm.size());
  std::string lastDepthPng;
  double lastDepthTime_s = -1;

  auto writeDepth = [&](double t_s, const std::string& png) -> Status {
    const cv::Mat depth = cv::imread(png, cv::IMREAD_UNCHANGED);
    if (depth.empty() || depth.type() != CV_16UC1 || depth.cols != kWidth || depth.rows != kHeight)
      return {ErrorCode::InvalidArgument, png + ": not a 640x480 16-bit depth PNG"};
    for (int v = 0; v < kHeight; ++v)
      for (int u = 0; u < kWidth; ++u)
        mm[static_cast<size_t>(v) * kWidth + u] = static_cast<uint16_t>(
            std::lround(depth.at<uint16_t>(v, u) * 1000.0 / source.depthFactor));
    // What the IR camera saw: the registered depth moved back into its view, in raw units.
    hal::freenect::reprojectDepth(mm, colorView, hal::freenect::irView(model),
                                  -model.colorOffset_mm(), kWidth, kHeight, irMm);
    for (size_t i = 0; i < raw.size(); ++i)
      raw[i] = irMm[i] == 0 ? hal::freenect::kRawNoValue
                            : hal::freenect::millimetresToRaw(model, irMm[i]);
    const double host_s = kHostEpoch_s + (t_s - t0);
    const std::string name = fileName('d', host_s, ticksAt(t_s - t0), "pgm");
    if (Status s = writeFile(dir / name, "P5 640 480 65535\n", raw.data(), raw.size() * 2); !s)
      return s;
    index << name << "\n";
    return Status::ok();
  };

  for (const DumpFrame& frame : source.frames) {
    // Depth first when it was taken first, as the Kinect delivers them.
    const bool newDepth = frame.depthTime_s && *frame.depthTime_s != lastDepthTime_s;
    if (newDepth && *frame.depthTime_s <= frame.colorTime_s) {
      if (Status s = writeDepth(*frame.depthTime_s, frame.depthPng); !s) return s;
      lastDepthTime_s = *frame.depthTime_s;
    }
    const cv::Mat bgr = cv::imread(frame.colorPng, cv::IMREAD_COLOR);
    if (bgr.empty() || bgr.cols != kWidth || bgr.rows != kHeight)
      return {ErrorCode::InvalidArgument, frame.colorPng + ": not a 640x480 colour PNG"};
    for (int v = 0; v < kHeight; ++v)
      for (int u = 0; u < kWidth; ++u) {
        const cv::Vec3b& p = bgr.at<cv::Vec3b>(v, u);
        uint8_t* out = rgb.data() + 3 * (static_cast<size_t>(v) * kWidth + u);
        out[0] = p[2];
        out[1] = p[1];
        out[2] = p[0];
      }
    const double t = frame.colorTime_s - t0;
    const double host_s = kHostEpoch_s + t;
    const uint32_t ticks = ticksAt(t);
    const std::string name = fileName('r', host_s, ticks, "ppm");
    if (Status s = writeFile(dir / name, "P6 640 480 255\n", rgb.data(), rgb.size()); !s) return s;
    index << name << "\n";
    // The tilt state fakenect-record takes after each event (last frame's ticks).
    const bool changed = options.pitchChangeAt_s && frame.colorTime_s - t0 >= *options.pitchChangeAt_s;
    const bool turned = options.rollChangeAt_s && frame.colorTime_s - t0 >= *options.rollChangeAt_s;
    std::array<double, 3> g =
        changed ? pitched(source.gravity_C, options.pitchChange_deg) : source.gravity_C;
    if (turned) g = rolled(g, options.rollChange_deg);
    const std::array<int16_t, 3> counts = hal::freenect::accelerometerFromGravity(g);
    freenect_raw_tilt_state state{};
    state.accelerometer_x = counts[0];
    state.accelerometer_y = counts[1];
    state.accelerometer_z = counts[2];
    state.tilt_angle = 0;  // the motor's own reading: left alone, level on its base
    state.tilt_status = TILT_STATUS_STOPPED;
    const std::string accel = fileName('a', host_s + 0.000001, ticks, "dump");
    if (Status s = writeFile(dir / accel, "", &state, sizeof state); !s) return s;
    index << accel << "\n";
    if (newDepth && *frame.depthTime_s > frame.colorTime_s) {
      if (Status s = writeDepth(*frame.depthTime_s, frame.depthPng); !s) return s;
      lastDepthTime_s = *frame.depthTime_s;
    }
  }
  index.close();
  if (!index) return {ErrorCode::IoError, "cannot write " + (dir / "INDEX.txt").string()};
  return Status::ok();
}

}  // namespace armcap::test
