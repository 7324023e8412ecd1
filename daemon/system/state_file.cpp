// writeFileAtomically (state_file.h): temporary file, fsync, rename, fsync of the folder.
#include <armcap/daemon/state_file.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace armcap::daemon {

namespace {

std::string folderOf(const std::string& path) {
  const size_t slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

}  // namespace

void writeFileAtomically(const std::string& path, const std::string& text, const std::string& what,
                         unsigned mode) {
  const std::string temporary = path + ".tmp." + std::to_string(::getpid());
  const auto failure = [&](const char* step) {
    const std::string reason = std::string(step) + ": " + std::strerror(errno);
    ::unlink(temporary.c_str());
    return std::runtime_error(path + ": cannot write the " + what + ": " + reason);
  };
  // O_EXCL after an unlink: a leftover of a crashed run (same pid after a reboot) goes, and
  // no other file is ever written through a link planted there.
  ::unlink(temporary.c_str());
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC,
                        static_cast<mode_t>(mode));
  if (fd < 0) throw failure("open");
  // The umask may have taken bits away; the mode asked for is the mode the file gets.
  if (::fchmod(fd, static_cast<mode_t>(mode)) != 0) {
    const int saved = errno;
    ::close(fd);
    errno = saved;
    throw failure("chmod");
  }
  for (size_t done = 0; done < text.size();) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int saved = n < 0 ? errno : ENOSPC;
      ::close(fd);
      errno = saved;
      throw failure("write");
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) {
    const int saved = errno;
    ::close(fd);
    errno = saved;
    throw failure("fsync");
  }
  if (::close(fd) != 0) throw failure("close");
  if (::rename(temporary.c_str(), path.c_str()) != 0) throw failure("rename");
  // The rename itself is on the disk once the folder is.
  const int folder = ::open(folderOf(path).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (folder >= 0) {
    (void)::fsync(folder);
    ::close(folder);
  }
}

}  // namespace armcap::daemon
