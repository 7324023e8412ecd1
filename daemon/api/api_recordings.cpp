// A deleted session's kept images: removed only from inside the recordings directory.
#include <armcap/daemon/api_recordings.h>

#include <filesystem>
#include <system_error>

namespace armcap::daemon {

namespace fs = std::filesystem;

namespace {

// Whether every component of root starts path and path has at least one more (both resolved).
bool strictlyInside(const fs::path& path, const fs::path& root) {
  auto p = path.begin();
  for (auto r = root.begin(); r != root.end(); ++r, ++p) {
    if (r->empty()) continue;  // a trailing separator's empty last element
    if (p == path.end() || *p != *r) return false;
  }
  return p != path.end() && !p->empty();
}

}  // namespace

RecordingRemoval removeSessionRecording(const std::string& recordingPath,
                                        const std::string& recordingsDir) {
  RecordingRemoval out;
  if (recordingPath.empty()) return out;
  // Without a trailing separator: "session-3/" would make lstat() follow a link of that name.
  fs::path lexical = fs::path(recordingPath).lexically_normal();
  if (lexical.filename().empty()) lexical = lexical.parent_path();
  std::error_code ec;
  const fs::file_status status = fs::symlink_status(lexical, ec);
  if (status.type() == fs::file_type::not_found) return out;
  if (ec) {
    out.outcome = RecordingRemoval::Outcome::Failed;
    out.error = recordingPath + ": " + ec.message();
    return out;
  }
  out.outcome = RecordingRemoval::Outcome::Outside;
  if (fs::is_symlink(status)) {
    out.error = recordingPath + " is a symbolic link (not followed)";
    return out;
  }
  // The folder's own name is not a link (checked above), so resolving its parent resolves
  // it: a state dir reached through a link (/var/lib/armcap -> /data/armcap) still matches.
  const fs::path name = lexical.filename();
  const fs::path folder = fs::weakly_canonical(lexical.parent_path(), ec) / name;
  std::error_code rootEc;
  const fs::path root = fs::weakly_canonical(recordingsDir, rootEc);
  if (ec || rootEc || name.empty() || name == "." || name == ".." ||
      !strictlyInside(folder, root)) {
    out.error = recordingPath + " is not inside the recordings directory " + recordingsDir +
                " ([session] recording_dir)";
    return out;
  }
  out.folder = folder.string();
  const uintmax_t removed = fs::remove_all(folder, ec);
  if (ec) {
    out.outcome = RecordingRemoval::Outcome::Failed;
    out.error = "cannot remove " + out.folder + ": " + ec.message();
    return out;
  }
  out.outcome = RecordingRemoval::Outcome::Removed;
  out.entries = removed;
  return out;
}

}  // namespace armcap::daemon
