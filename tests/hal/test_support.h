// Helpers for the HAL tests: a temporary directory and small file writers.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

namespace armcap::hal::test {

/// A fresh directory under $TMPDIR, removed (with everything in it) at scope exit.
class TempDir {
 public:
  TempDir() {
    const char* base = std::getenv("TMPDIR");
    std::string pattern =
        (std::filesystem::path(base ? base : "/tmp") / "armcap-hal-test-XXXXXX").string();
    std::vector<char> buffer(pattern.begin(), pattern.end());
    buffer.push_back('\0');
    if (!mkdtemp(buffer.data())) throw std::runtime_error("mkdtemp failed");
    path_ = buffer.data();
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::string str() const { return path_.string(); }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

inline void writeText(const std::string& path, const std::string& text) {
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  ASSERT_TRUE(out.good()) << path;
}

inline std::string readText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// A camera.json of the given size with TUM's intrinsics.
inline std::string cameraJson(int width, int height, double depthFactor = 5000) {
  return "{\"width\": " + std::to_string(width) + ", \"height\": " + std::to_string(height) +
         ", \"fx\": 525.0, \"fy\": 525.0, \"cx\": 319.5, \"cy\": 239.5, \"depth_factor\": " +
         std::to_string(depthFactor) + "}\n";
}

/// Deterministic pseudo-random image content, so that pixel comparisons mean something.
inline std::vector<uint8_t> noiseBgr(int width, int height, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<uint8_t> pixels(static_cast<std::size_t>(width) * height * 3);
  for (uint8_t& p : pixels) p = static_cast<uint8_t>(rng() & 0xff);
  return pixels;
}

inline std::vector<uint16_t> noiseDepth(int width, int height, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<uint16_t> depth(static_cast<std::size_t>(width) * height);
  for (uint16_t& d : depth) d = static_cast<uint16_t>(rng() % 5 == 0 ? 0 : 2000 + rng() % 40000);
  return depth;
}

}  // namespace armcap::hal::test
