// Reading a recording's index files (rgb.txt, depth.txt) and pairing colour with depth.
#include <armcap/hal/recording.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>

namespace armcap::hal {
namespace {

namespace fs = std::filesystem;

Status lineError(const std::string& file, int line, const std::string& what) {
  return {ErrorCode::InvalidArgument, file + ":" + std::to_string(line) + ": " + what};
}

// Splits on spaces and tabs (TUM files use one space; tolerate more).
std::vector<std::string> fields(const std::string& line) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

// A decimal number that uses the whole field ("1305031102.175304"; not "12abc", "nan").
std::optional<double> parseSeconds(const std::string& field) {
  errno = 0;
  char* end = nullptr;
  const double value = std::strtod(field.c_str(), &end);
  if (end != field.c_str() + field.size() || errno == ERANGE || !std::isfinite(value))
    return std::nullopt;
  return value;
}

// The data lines of a timestamped text file (rgb.txt, depth.txt, gravity.txt): comments (#)
// and blank lines skipped, a NUL byte refused, and a timestamp in the first field that
// increases line by line. onLine(fields, timestamp, lineNumber) takes each and returns
// an error to stop.
template <typename OnLine>
Status readTimestampedLines(const std::string& path, const std::string& displayName,
                            const std::string& expected, std::size_t fieldCount, OnLine onLine) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status{ErrorCode::NotFound, displayName + " does not exist or cannot be read"};
  std::string line;
  int lineNumber = 0;
  std::optional<double> last_s;
  int lastLine = 0;
  while (std::getline(in, line)) {
    ++lineNumber;
    if (!line.empty() && line.back() == '\r') line.pop_back();  // files written on Windows
    const std::vector<std::string> parts = fields(line);
    if (parts.empty() || parts[0][0] == '#') continue;
    if (line.find('\0') != std::string::npos)
      return lineError(displayName, lineNumber, "garbled line (contains a NUL byte)");
    if (parts.size() != fieldCount)
      return lineError(displayName, lineNumber,
                       "expected \"" + expected + "\", found " + std::to_string(parts.size()) +
                           (parts.size() == 1 ? " field (truncated line?)" : " fields"));
    const std::optional<double> timestamp = parseSeconds(parts[0]);
    if (!timestamp)
      return lineError(displayName, lineNumber,
                       "timestamp \"" + parts[0] + "\" is not a decimal number of seconds");
    if (last_s && *timestamp <= *last_s)
      return lineError(displayName, lineNumber,
                       "timestamp " + parts[0] + " s does not increase (line " +
                           std::to_string(lastLine) + " has " + formatTimestamp(*last_s) + " s)");
    if (Status s = onLine(parts, *timestamp, lineNumber); !s) return s;
    last_s = timestamp;
    lastLine = lineNumber;
  }
  if (in.bad()) return Status{ErrorCode::IoError, displayName + ": read failed"};
  return Status::ok();
}

}  // namespace

Result<std::vector<IndexEntry>> readIndexFile(const std::string& path,
                                              const std::string& displayName) {
  std::vector<IndexEntry> entries;
  const Status read = readTimestampedLines(
      path, displayName, "<timestamp_s> <path>", 2,
      [&](const std::vector<std::string>& parts, double timestamp_s, int line) {
        if (fs::path(parts[1]).is_absolute())
          return lineError(displayName, line,
                           "path \"" + parts[1] + "\" must be relative to the recording directory");
        entries.push_back({timestamp_s, parts[1], line});
        return Status::ok();
      });
  if (!read) return read;
  return entries;
}

Result<std::vector<GravityEntry>> readGravityFile(const std::string& path) {
  const std::string name = "gravity.txt";
  std::vector<GravityEntry> entries;
  const Status read = readTimestampedLines(
      path, name, "<timestamp_s> <gx> <gy> <gz>", 4,
      [&](const std::vector<std::string>& parts, double timestamp_s, int line) {
        std::array<double, 3> g{};
        for (int i = 0; i < 3; ++i) {
          const std::optional<double> value = parseSeconds(parts[i + 1]);
          if (!value) return lineError(name, line, "gx gy gz must be decimal numbers");
          g[i] = *value;
        }
        const double n = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
        if (!(n >= 0.5 && n <= 1.5))
          return lineError(name, line, "gravity vector of length " + std::to_string(n) +
                                           " (a unit vector is expected)");
        entries.push_back({timestamp_s, {g[0] / n, g[1] / n, g[2] / n}, line});
        return Status::ok();
      });
  if (!read) return read;
  return entries;
}

Result<RecordingContents> openRecording(const std::string& directory) {
  std::error_code ec;
  if (!fs::is_directory(directory, ec))
    return Status{ErrorCode::NotFound, "recording " + directory + " is not a directory"};
  const fs::path root(directory);

  RecordingContents contents;
  contents.directory = directory;

  const fs::path cameraPath = root / "camera.json";
  if (!fs::exists(cameraPath, ec))
    return Status{ErrorCode::NotFound, "camera.json is missing in " + directory +
                                           " (intrinsics and depth_factor are required)"};
  Result<CameraInfo> camera = readCameraJson(cameraPath.string());
  if (!camera) return camera.status();
  contents.camera = camera.value();
  contents.camera.serial = directory;

  const fs::path subjectPath = root / "subject.json";
  if (fs::exists(subjectPath, ec)) {
    Result<SubjectInfo> subject = readSubjectJson(subjectPath.string());
    if (!subject) return subject.status();
    contents.subject = subject.value();
  }

  struct List {
    const char* name;
    std::vector<IndexEntry>* entries;
  };
  for (const List& list : {List{"rgb.txt", &contents.color}, List{"depth.txt", &contents.depth}}) {
    const fs::path indexPath = root / list.name;
    if (!fs::exists(indexPath, ec))
      return Status{ErrorCode::NotFound, std::string(list.name) + " is missing in " + directory};
    Result<std::vector<IndexEntry>> entries = readIndexFile(indexPath.string(), list.name);
    if (!entries) return entries.status();
    for (const IndexEntry& entry : entries.value()) {
      if (!fs::is_regular_file(root / entry.path, ec))
        return Status{ErrorCode::NotFound, "file " + entry.path + " listed in " + list.name + ":" +
                                               std::to_string(entry.line) + " does not exist"};
    }
    *list.entries = std::move(entries.value());
  }
  if (contents.color.empty()) return Status{ErrorCode::InvalidArgument, "rgb.txt lists no frames"};
  if (const fs::path gravityPath = root / "gravity.txt"; fs::exists(gravityPath, ec)) {
    Result<std::vector<GravityEntry>> gravity = readGravityFile(gravityPath.string());
    if (!gravity) return gravity.status();
    contents.gravity = std::move(gravity.value());
  }

  // Nominal rate from the median colour interval: robust to dropped frames (a Kinect
  // delivers 25-30 Hz with jitter, hal/recording.md).
  if (contents.color.size() >= 2) {
    std::vector<double> intervals;
    for (std::size_t i = 1; i < contents.color.size(); ++i)
      intervals.push_back(contents.color[i].timestamp_s - contents.color[i - 1].timestamp_s);
    std::nth_element(intervals.begin(), intervals.begin() + intervals.size() / 2, intervals.end());
    contents.camera.nominalRateHz = 1.0 / intervals[intervals.size() / 2];
  }
  return contents;
}

std::vector<FramePair> associateFrames(const std::vector<double>& color_s,
                                       const std::vector<double>& depth_s, double maxPairGap_s) {
  // hal/recording.md: each colour frame gets the depth frame nearest in time, strictly closer
  // than the gap (associate.py's "<"). Not associate.py's greedy one-to-one matching: there a
  // colour frame whose nearest depth frame went to a closer colour frame lost its depth (or
  // took a farther one) although a depth frame lay within the gap; after a dropped depth
  // frame, both neighbouring colour frames now share the one depth frame left between them.
  // Both lists increase, so the nearest depth frame only moves forward: one merge pass.
  std::vector<FramePair> pairs(color_s.size());
  std::size_t next = 0;  // first depth frame later than the current colour frame
  for (std::size_t c = 0; c < color_s.size(); ++c) {
    pairs[c].color = c;
    while (next < depth_s.size() && depth_s[next] <= color_s[c]) ++next;
    // The candidates are the last depth frame at or before the colour frame and the first
    // after it; a tie goes to the earlier one.
    std::optional<std::size_t> nearest;
    double nearestGap_s = maxPairGap_s;
    if (next > 0 && color_s[c] - depth_s[next - 1] < nearestGap_s) {
      nearest = next - 1;
      nearestGap_s = color_s[c] - depth_s[next - 1];
    }
    if (next < depth_s.size() && depth_s[next] - color_s[c] < nearestGap_s) nearest = next;
    pairs[c].depth = nearest;
  }
  return pairs;
}

}  // namespace armcap::hal
