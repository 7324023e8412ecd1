// DiskReserve: a preallocated file given back when the disk fills (disk_reserve.h).
#include "disk_reserve.h"

#include <fcntl.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace armcap::daemon {

DiskReserve::DiskReserve(std::string path, int64_t bytes) : path_(std::move(path)), bytes_(bytes) {}

bool DiskReserve::take(std::string& why) {
  if (held_) return true;
  // No O_TRUNC: a reserve left by an earlier run keeps its blocks, so taking it back needs
  // no new room (truncating first could lose it to whoever fills the disk meanwhile).
  const int fd = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0600);
  if (fd < 0) {
    why = path_ + ": " + std::strerror(errno);
    return false;
  }
  // posix_fallocate allocates real blocks (glibc writes them where the filesystem has no
  // fallocate), so the room is ours; it returns the error rather than setting errno.
  const int rc = ::posix_fallocate(fd, 0, static_cast<off_t>(bytes_));
  ::close(fd);
  if (rc != 0) {
    why = path_ + ": " + std::strerror(rc);
    ::unlink(path_.c_str());  // a partly allocated reserve would only eat the room it lacks
    return false;
  }
  held_ = true;
  return true;
}

bool DiskReserve::release() {
  held_ = false;
  return ::unlink(path_.c_str()) == 0;
}

int64_t freeBytesFor(const std::string& path) {
  struct statvfs fs {};
  if (::statvfs(path.c_str(), &fs) != 0) return -1;
  return static_cast<int64_t>(fs.f_bavail) * static_cast<int64_t>(fs.f_frsize);
}

}  // namespace armcap::daemon
