// Writing a recording directory frame by frame (hal/recording.md), crash-tolerant.
#include <armcap/hal/recording.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace armcap::hal {
namespace {

namespace fs = std::filesystem;

// One index file (rgb.txt or depth.txt) and what was last written to it.
struct IndexStream {
  std::FILE* file = nullptr;
  std::string name;  // "rgb.txt"
  std::string folder;
  std::optional<double> lastTimestamp_s;  // as re-read from its 6-decimal text
  std::size_t framesWritten = 0;
};

Status openIndex(IndexStream& index, const fs::path& root, const char* name, const char* folder,
                 const char* what) {
  index.name = name;
  index.folder = folder;
  const std::string path = (root / name).string();
  index.file = std::fopen(path.c_str(), "wx");  // "x": never overwrite another recording
  if (!index.file)
    return {ErrorCode::IoError, path + ": cannot be created (" + std::strerror(errno) + ")"};
  std::fprintf(index.file, "# %s written by armcap\n# timestamp filename\n", what);
  std::fflush(index.file);
  return Status::ok();
}

}  // namespace

std::string formatTimestamp(double timestamp_s) {
  char text[64];
  std::snprintf(text, sizeof text, "%.6f", timestamp_s);
  return text;
}

struct RecordingWriter::Impl {
  fs::path root;
  std::string directory;
  CameraInfo camera;
  RecordingWriterOptions options;
  IndexStream color;
  IndexStream depth;
  IndexStream gravity;  // gravity.txt, opened at the first accelerometer reading

  // Writes image as <folder>/<timestamp>.png, then its line in the index, then flushes:
  // the line only appears once its file is complete.
  Status writeImage(IndexStream& index, double timestamp_s, int width, int height,
                    const cv::Mat& image) {
    if (!index.file) return {ErrorCode::InvalidState, "recording writer is not open"};
    if (!std::isfinite(timestamp_s))
      return {ErrorCode::InvalidArgument, index.name + ": timestamp is not finite"};
    if (width != camera.intrinsics.width || height != camera.intrinsics.height)
      return {ErrorCode::InvalidArgument, index.name + ": image is " + std::to_string(width) + "x" +
                                              std::to_string(height) + ", camera.json says " +
                                              std::to_string(camera.intrinsics.width) + "x" +
                                              std::to_string(camera.intrinsics.height)};
    const std::string stamp = formatTimestamp(timestamp_s);
    const double written_s = std::strtod(stamp.c_str(), nullptr);
    if (index.lastTimestamp_s && written_s <= *index.lastTimestamp_s)
      return {ErrorCode::InvalidArgument, index.name + ": timestamp " + stamp +
                                              " s does not increase (previous " +
                                              formatTimestamp(*index.lastTimestamp_s) + " s)"};
    const std::string relative = index.folder + "/" + stamp + ".png";
    const std::string path = (root / relative).string();
    try {
      std::vector<int> params;
      if (options.pngCompression >= 0)
        params = {cv::IMWRITE_PNG_COMPRESSION, options.pngCompression};
      if (!cv::imwrite(path, image, params))
        return {ErrorCode::IoError, path + ": could not be written"};
    } catch (const cv::Exception& e) {
      return {ErrorCode::IoError, path + ": could not be written (" + e.err + ")"};
    }
    if (std::fprintf(index.file, "%s %s\n", stamp.c_str(), relative.c_str()) < 0 ||
        std::fflush(index.file) != 0)
      return {ErrorCode::IoError,
              (root / index.name).string() + ": write failed (" + std::strerror(errno) + ")"};
    index.lastTimestamp_s = written_s;
    ++index.framesWritten;
    return Status::ok();
  }
};

RecordingWriter::RecordingWriter() = default;
RecordingWriter::~RecordingWriter() { close(); }
RecordingWriter::RecordingWriter(RecordingWriter&&) noexcept = default;
RecordingWriter& RecordingWriter::operator=(RecordingWriter&& other) noexcept {
  if (this != &other) {
    close();
    impl_ = std::move(other.impl_);
  }
  return *this;
}

Status RecordingWriter::open(const std::string& directory, const CameraInfo& camera,
                             const RecordingWriterOptions& options) {
  if (isOpen()) return {ErrorCode::InvalidState, "recording writer is already open"};
  if (options.pngCompression < -1 || options.pngCompression > 9)
    return {ErrorCode::InvalidArgument, "pngCompression must be 0-9, or -1 for the fast default"};
  if (camera.intrinsics.width <= 0 || camera.intrinsics.height <= 0 || camera.depthFactor <= 0)
    return {ErrorCode::InvalidArgument, "camera info has no image size or depth factor"};

  auto impl = std::make_unique<Impl>();
  impl->root = directory;
  impl->directory = directory;
  impl->camera = camera;
  impl->options = options;
  std::error_code ec;
  for (const char* name : {"rgb.txt", "depth.txt", "gravity.txt"}) {
    if (fs::exists(impl->root / name, ec))
      return {ErrorCode::InvalidArgument,
              directory + " already holds a recording (" + name + " exists); not overwriting it"};
  }
  for (const char* folder : {"rgb", "depth"}) {
    fs::create_directories(impl->root / folder, ec);
    if (ec)
      return {ErrorCode::IoError,
              (impl->root / folder).string() + ": cannot be created (" + ec.message() + ")"};
  }
  if (Status s = writeCameraJson((impl->root / "camera.json").string(), camera); !s) return s;
  if (Status s = openIndex(impl->color, impl->root, "rgb.txt", "rgb", "colour images"); !s)
    return s;
  if (Status s = openIndex(impl->depth, impl->root, "depth.txt", "depth", "depth maps"); !s) {
    std::fclose(impl->color.file);
    return s;
  }
  impl_ = std::move(impl);
  return Status::ok();
}

bool RecordingWriter::isOpen() const { return impl_ && impl_->color.file; }

Status RecordingWriter::writeSubject(const SubjectInfo& subject) {
  if (!isOpen()) return {ErrorCode::InvalidState, "recording writer is not open"};
  return writeSubjectJson((impl_->root / "subject.json").string(), subject);
}

Status RecordingWriter::writeColor(double timestamp_s, int width, int height, const uint8_t* bgr) {
  if (!isOpen()) return {ErrorCode::InvalidState, "recording writer is not open"};
  if (!bgr) return {ErrorCode::InvalidArgument, "rgb.txt: no colour pixels"};
  // cv::Mat over the caller's buffer: no copy (const_cast: imwrite only reads it).
  const cv::Mat image(height, width, CV_8UC3, const_cast<uint8_t*>(bgr));
  return impl_->writeImage(impl_->color, timestamp_s, width, height, image);
}

Status RecordingWriter::writeDepth(double timestamp_s, int width, int height,
                                   const uint16_t* depth) {
  if (!isOpen()) return {ErrorCode::InvalidState, "recording writer is not open"};
  if (!depth) return {ErrorCode::InvalidArgument, "depth.txt: no depth values"};
  const cv::Mat image(height, width, CV_16UC1, const_cast<uint16_t*>(depth));
  return impl_->writeImage(impl_->depth, timestamp_s, width, height, image);
}

Status RecordingWriter::writeGravity(double timestamp_s, const std::array<double, 3>& down_C) {
  if (!isOpen()) return {ErrorCode::InvalidState, "recording writer is not open"};
  IndexStream& index = impl_->gravity;
  if (!std::isfinite(timestamp_s) || !std::isfinite(down_C[0]) || !std::isfinite(down_C[1]) ||
      !std::isfinite(down_C[2]))
    return {ErrorCode::InvalidArgument, "gravity.txt: reading is not finite"};
  const std::string stamp = formatTimestamp(timestamp_s);
  const double written_s = std::strtod(stamp.c_str(), nullptr);
  if (index.lastTimestamp_s && written_s <= *index.lastTimestamp_s)
    return {ErrorCode::InvalidArgument, "gravity.txt: timestamp " + stamp +
                                            " s does not increase (previous " +
                                            formatTimestamp(*index.lastTimestamp_s) + " s)"};
  if (!index.file) {
    index.name = "gravity.txt";
    const std::string path = (impl_->root / index.name).string();
    index.file = std::fopen(path.c_str(), "wx");
    if (!index.file)
      return {ErrorCode::IoError, path + ": cannot be created (" + std::strerror(errno) + ")"};
    std::fprintf(index.file,
                 "# accelerometer written by armcap: gravity in the camera frame (x right, y "
                 "down, z forward)\n# timestamp gx gy gz\n");
  }
  if (std::fprintf(index.file, "%s %.6f %.6f %.6f\n", stamp.c_str(), down_C[0], down_C[1],
                   down_C[2]) < 0 ||
      std::fflush(index.file) != 0)
    return {ErrorCode::IoError,
            (impl_->root / index.name).string() + ": write failed (" + std::strerror(errno) + ")"};
  index.lastTimestamp_s = written_s;
  ++index.framesWritten;
  return Status::ok();
}

Status RecordingWriter::write(const Frame& frame) {
  const std::size_t pixels = static_cast<std::size_t>(frame.width) * frame.height;
  if (frame.colorBgr.size() != pixels * 3)
    return {ErrorCode::InvalidArgument, "frame colour buffer does not hold width*height*3 bytes"};
  if (frame.hasDepth() && frame.depth.size() != pixels)
    return {ErrorCode::InvalidArgument, "frame depth buffer does not hold width*height values"};
  // Depth first: then a colour line in rgb.txt always has its depth partner on disk.
  if (frame.hasDepth()) {
    if (Status s = writeDepth(frame.deviceTime_s, frame.width, frame.height, frame.depth.data());
        !s)
      return s;
  }
  if (Status s = writeColor(frame.deviceTime_s, frame.width, frame.height, frame.colorBgr.data());
      !s)
    return s;
  // After the colour line: a reading in gravity.txt always has its colour frame on disk.
  if (frame.gravity_C) return writeGravity(frame.deviceTime_s, *frame.gravity_C);
  return Status::ok();
}

std::size_t RecordingWriter::colorFramesWritten() const {
  return impl_ ? impl_->color.framesWritten : 0;
}
std::size_t RecordingWriter::depthFramesWritten() const {
  return impl_ ? impl_->depth.framesWritten : 0;
}
const std::string& RecordingWriter::directory() const {
  static const std::string kNone;
  return impl_ ? impl_->directory : kNone;
}

Status RecordingWriter::close() {
  if (!impl_) return Status::ok();
  Status result;
  for (IndexStream* index : {&impl_->color, &impl_->depth, &impl_->gravity}) {
    if (index->file && std::fclose(index->file) != 0 && result)
      result = {ErrorCode::IoError, (impl_->root / index->name).string() + ": close failed"};
    index->file = nullptr;
  }
  return result;
}

}  // namespace armcap::hal
