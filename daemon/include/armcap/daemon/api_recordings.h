// DELETE /api/v1/sessions/{id}'s part on disk: a session's kept images ([session]
// keep_recording), removed only from inside the configured recordings directory.
#pragma once

#include <cstdint>
#include <string>

namespace armcap::daemon {

/// What removeSessionRecording did.
struct RecordingRemoval {
  enum class Outcome {
    Absent,   ///< no path stored, or nothing there (already gone): nothing to do
    Removed,  ///< the folder and everything in it are gone
    Outside,  ///< refused, nothing touched: not inside recordingsDir, or a symbolic link
    Failed,   ///< removing failed part way or before starting (error says why)
  };
  Outcome outcome = Outcome::Absent;
  std::string folder;     ///< Removed / Failed: the resolved folder
  uintmax_t entries = 0;  ///< Removed: files and folders removed, the folder included
  std::string error;      ///< Outside / Failed: one line
};

/// Removes recordingPath (sessions.recording_path) with everything in it, if it lies
/// strictly inside recordingsDir (DaemonConfig::recordingsPath()) once both are resolved
/// (symbolic links in their parents followed, "." and ".." gone). The path itself must not be
/// a symbolic link: one could lead to another session's folder or out of the directory. Links
/// inside the folder are removed, never followed.
///
/// Threads: any; the caller keeps the session from being recorded or processed meanwhile.
RecordingRemoval removeSessionRecording(const std::string& recordingPath,
                                        const std::string& recordingsDir);

}  // namespace armcap::daemon
