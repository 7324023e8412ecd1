// The replay camera: decodes a recording's PNGs into Frames, at real-time pace or at once.
#include <armcap/hal/camera_replay.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <thread>

namespace armcap::hal {
namespace {

// A gravity.txt reading belongs to the colour frame of its timestamp (written with the same
// 6 decimals); a microsecond of slack for the rounding.
constexpr double kGravityPairGap_s = 2e-6;

// "8-bit 3-channel" for messages about a decoded image.
std::string describe(const cv::Mat& image) {
  const char* depth = "unknown-depth";
  switch (image.depth()) {
    case CV_8U:
      depth = "8-bit";
      break;
    case CV_16U:
      depth = "16-bit";
      break;
    case CV_32F:
      depth = "32-bit float";
      break;
    default:
      break;
  }
  return std::string(depth) + " " + std::to_string(image.channels()) + "-channel";
}

// Decodes entry into image, checking its type and size; one line naming file and line.
Status decode(const std::string& directory, const IndexEntry& entry, const char* indexName,
              int expectedType, const char* expectedWhat, const Intrinsics& intrinsics,
              cv::Mat& image) {
  const std::string where = entry.path + " (" + indexName + ":" + std::to_string(entry.line) + ")";
  const std::string path = (std::filesystem::path(directory) / entry.path).string();
  try {
    image = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return {ErrorCode::InvalidArgument, where + ": cannot be decoded (" + e.err + ")"};
  }
  if (image.empty())
    return {ErrorCode::InvalidArgument, where +
                                            ": cannot be decoded as an image (missing, "
                                            "truncated or not PNG/JPEG)"};
  if (image.type() != expectedType)
    return {ErrorCode::InvalidArgument,
            where + ": is " + describe(image) + ", expected " + expectedWhat};
  if (image.cols != intrinsics.width || image.rows != intrinsics.height)
    return {ErrorCode::InvalidArgument, where + ": is " + std::to_string(image.cols) + "x" +
                                            std::to_string(image.rows) + ", camera.json says " +
                                            std::to_string(intrinsics.width) + "x" +
                                            std::to_string(intrinsics.height)};
  return Status::ok();
}

// Copies a decoded image into a tightly packed vector (imread gives continuous Mats).
template <typename T>
void copyPixels(const cv::Mat& image, std::vector<T>& out) {
  const std::size_t count = image.total() * image.channels();
  out.resize(count);
  std::memcpy(out.data(), image.ptr(), count * sizeof(T));
}

}  // namespace

CameraReplay::CameraReplay(ReplayOptions options) : options_(std::move(options)) {}

CameraReplay::~CameraReplay() {
  close();
}

Status CameraReplay::open() {
  if (state_ != State::Closed) return {ErrorCode::InvalidState, "replay camera is already open"};
  if (!(options_.maxPairGap_s >= 0))
    return {ErrorCode::InvalidArgument, "max_pair_gap_s must be >= 0 seconds"};
  Result<RecordingContents> contents = openRecording(options_.directory);
  if (!contents) return contents.status();
  contents_ = std::move(contents.value());

  std::vector<double> color_s, depth_s;
  color_s.reserve(contents_.color.size());
  depth_s.reserve(contents_.depth.size());
  for (const IndexEntry& e : contents_.color) color_s.push_back(e.timestamp_s);
  for (const IndexEntry& e : contents_.depth) depth_s.push_back(e.timestamp_s);
  pairs_ = associateFrames(color_s, depth_s, options_.maxPairGap_s);
  // gravity.txt is written at the colour frames' own timestamps: pairing finds each one's.
  std::vector<double> gravity_s;
  for (const GravityEntry& e : contents_.gravity) gravity_s.push_back(e.timestamp_s);
  gravityOf_.assign(color_s.size(), std::nullopt);
  if (!gravity_s.empty())
    for (const FramePair& p : associateFrames(color_s, gravity_s, kGravityPairGap_s))
      gravityOf_[p.color] = p.depth;

  error_ = Status::ok();
  next_ = 0;
  state_ = State::Open;
  return Status::ok();
}

const CameraInfo& CameraReplay::info() const { return contents_.camera; }

Status CameraReplay::start() {
  if (state_ == State::Closed) return {ErrorCode::InvalidState, "replay camera is not open"};
  if (state_ == State::Streaming)
    return {ErrorCode::InvalidState, "replay camera is already streaming"};
  next_ = 0;
  paceOrigin_ = 0;
  delivered_ = 0;
  passes_ = 0;
  passOffset_s_ = 0;
  error_ = Status::ok();
  hostStart_s_ = monotonicNow_s();
  state_ = State::Streaming;
  return Status::ok();
}

Status CameraReplay::seek(double time_s) {
  if (state_ != State::Streaming)
    return {ErrorCode::InvalidState, "seek() on a replay camera that is not streaming"};
  if (!std::isfinite(time_s)) return {ErrorCode::InvalidArgument, "seek time is not finite"};
  const auto first =
      std::lower_bound(contents_.color.begin(), contents_.color.end(), time_s,
                       [](const IndexEntry& entry, double t) { return entry.timestamp_s < t; });
  next_ = static_cast<std::size_t>(first - contents_.color.begin());  // pairs_[i].color == i
  paceOrigin_ = std::min(next_, pairs_.size() - 1);
  hostStart_s_ = monotonicNow_s();
  error_ = Status::ok();
  return Status::ok();
}

ReadStatus CameraReplay::read(Frame& frame, int timeout_ms) {
  if (state_ != State::Streaming) {
    error_ = {ErrorCode::InvalidState, "read() on a replay camera that is not streaming"};
    return ReadStatus::Error;
  }
  if (!error_.isOk()) return ReadStatus::Error;
  if (next_ >= pairs_.size()) {
    if (!options_.loop || pairs_.empty()) return ReadStatus::EndOfStream;
    wrap();
  }

  const FramePair& pair = pairs_[next_];
  const IndexEntry& colorEntry = contents_.color[pair.color];

  if (options_.realTime) {
    // Frame i is due at hostStart + (t_i - t_0): the recording's own intervals, jitter
    // and dropped frames included.
    const double due_s = hostStart_s_ + (colorEntry.timestamp_s -
                                         contents_.color[pairs_[paceOrigin_].color].timestamp_s);
    const double wait_s = due_s - monotonicNow_s();
    if (wait_s > 0) {
      const double timeout_s = timeout_ms / 1000.0;
      if (wait_s > timeout_s) {
        if (timeout_s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(timeout_s));
        return ReadStatus::Timeout;
      }
      std::this_thread::sleep_for(std::chrono::duration<double>(wait_s));
    }
  }

  cv::Mat color;
  error_ = decode(contents_.directory, colorEntry, "rgb.txt", CV_8UC3, "8-bit 3-channel colour",
                  contents_.camera.intrinsics, color);
  if (!error_) return ReadStatus::Error;
  cv::Mat depth;
  if (pair.depth) {
    error_ = decode(contents_.directory, contents_.depth[*pair.depth], "depth.txt", CV_16UC1,
                    "16-bit 1-channel depth", contents_.camera.intrinsics, depth);
    if (!error_) return ReadStatus::Error;
  }

  frame.number = delivered_++;
  frame.deviceTime_s = colorEntry.timestamp_s + passOffset_s_;
  frame.width = color.cols;
  frame.height = color.rows;
  frame.depthFactor = contents_.camera.depthFactor;
  copyPixels(color, frame.colorBgr);
  if (pair.depth)
    copyPixels(depth, frame.depth);
  else
    frame.depth.clear();
  frame.gravity_C.reset();
  if (const std::optional<std::size_t> g = gravityOf_[pair.color])
    frame.gravity_C = contents_.gravity[*g].down_C;
  frame.hostMonotonic_s = monotonicNow_s();
  ++next_;
  return ReadStatus::Frame;
}

// Loop: the next pass starts one mean frame interval after this one's last frame, in the
// timestamps and, in real time, on the host clock (pacing restarts from frame 0).
void CameraReplay::wrap() {
  const double first_s = contents_.color[pairs_.front().color].timestamp_s;
  const double last_s = contents_.color[pairs_.back().color].timestamp_s;
  double interval_s = (last_s - first_s) / static_cast<double>(pairs_.size() - 1);
  if (!(interval_s > 0)) interval_s = 1 / 30.0;  // one frame (0 / 0), or equal timestamps
  const double originToLast_s = last_s - contents_.color[pairs_[paceOrigin_].color].timestamp_s;
  hostStart_s_ += originToLast_s + interval_s;
  passOffset_s_ += last_s - first_s + interval_s;
  paceOrigin_ = 0;
  next_ = 0;
  ++passes_;
}

void CameraReplay::stop() {
  if (state_ == State::Streaming) state_ = State::Open;
}

void CameraReplay::close() {
  stop();
  state_ = State::Closed;
  contents_ = RecordingContents{};
  pairs_.clear();
  next_ = 0;
}

Status CameraReplay::lastError() const { return error_; }

std::size_t CameraReplay::pairedFrameCount() const {
  std::size_t paired = 0;
  for (const FramePair& p : pairs_) paired += p.depth ? 1 : 0;
  return paired;
}

}  // namespace armcap::hal
