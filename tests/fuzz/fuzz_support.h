// Helpers shared by the fuzz targets: bytes as text, and a scratch directory per process.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace armcap::fuzz {

inline std::string asText(const uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

/// A fresh directory for this process, under /dev/shm when there is one (fuzzing writes a
/// file per input: a RAM file system keeps that from dominating), else $TMPDIR or /tmp.
/// Removed at exit. Throws std::runtime_error when none can be created.
inline const std::filesystem::path& scratchDirectory() {
  static const struct Scratch {
    std::filesystem::path path;
    Scratch() {
      const char* tmp = std::getenv("TMPDIR");
      std::string base = std::filesystem::is_directory("/dev/shm") ? "/dev/shm"
                         : tmp                                     ? tmp
                                                                   : "/tmp";
      std::string pattern = base + "/armcap-fuzz-XXXXXX";
      std::vector<char> buffer(pattern.begin(), pattern.end());
      buffer.push_back('\0');
      if (!mkdtemp(buffer.data())) throw std::runtime_error("mkdtemp failed under " + base);
      path = buffer.data();
    }
    ~Scratch() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  } scratch;
  return scratch.path;
}

/// Replaces a file's contents (binary, truncating).
inline void writeFile(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

/// A property a parser promised and broke: abort, so libFuzzer keeps the input as a crash.
[[noreturn]] inline void propertyFailed(const std::string& what) {
  std::fprintf(stderr, "fuzz property violated: %s\n", what.c_str());
  std::abort();
}

}  // namespace armcap::fuzz
