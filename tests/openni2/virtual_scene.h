// The deterministic scene the virtual OpenNI2 camera serves, shared by the driver and the tests.
//
// Frame n (1-based, as OpenNI counts) shows a horizontal colour gradient and a red square that
// moves 4 px a frame to the right, 1.000 m from the camera in front of a 2.000 m wall. The
// left-most 8 columns of depth are 0 ("no measurement"), as in a real Kinect's shadow band.
// Without depth-to-colour registration the depth image is shifted by kUnregisteredShift_px
// (the parallax between the IR and colour cameras), and with mirroring on both images are
// flipped left to right, so a test sees whether the backend set those flags.
#pragma once

#include <cstdint>

namespace armcap::testing {

constexpr int kSquareSide_px = 40;
constexpr int kSquareTop_px = 200;
constexpr int kUnregisteredShift_px = 12;
constexpr uint16_t kWallDepth_mm = 2000;
constexpr uint16_t kSquareDepth_mm = 1000;
constexpr int kShadowColumns = 8;
constexpr uint64_t kFirstTimestamp_us = 1000000;  // device clock at frame 1
constexpr float kHorizontalFov_rad = 1.0225f;     // 58.6 deg, a Carmine 1.09's colour camera
constexpr float kVerticalFov_rad = 0.7959f;       // 45.6 deg

/// Device timestamp of frame n at fps frames a second, microseconds.
inline uint64_t timestampUs(int n, int fps) {
  return kFirstTimestamp_us +
         static_cast<uint64_t>(n - 1) * 1000000ull / static_cast<uint64_t>(fps);
}

/// Left column of the square in frame n for an image width_px wide (unmirrored colour).
inline int squareLeft(int n, int width_px) {
  return (16 + 4 * (n - 1)) % (width_px - kSquareSide_px);
}

/// Whether pixel (x, y) of frame n lies in the square (unmirrored, colour geometry).
inline bool inSquare(int n, int x, int y, int width_px) {
  const int left = squareLeft(n, width_px);
  return x >= left && x < left + kSquareSide_px && y >= kSquareTop_px &&
         y < kSquareTop_px + kSquareSide_px;
}

/// Colour of pixel (x, y) in frame n as R, G, B (unmirrored).
inline void colorRgb(int n, int x, int y, int width_px, uint8_t rgb[3]) {
  if (inSquare(n, x, y, width_px)) {
    rgb[0] = 255;
    rgb[1] = 0;
    rgb[2] = 0;
    return;
  }
  rgb[0] = static_cast<uint8_t>((x + n) & 0xff);
  rgb[1] = static_cast<uint8_t>(y & 0xff);
  rgb[2] = static_cast<uint8_t>(64 + (x & 0x7f));
}

/// Depth of pixel (x, y) in frame n, millimetres (unmirrored); registered says whether depth
/// is aligned to the colour image or still in the IR camera's geometry.
inline uint16_t depthMm(int n, int x, int y, int width_px, bool registered) {
  if (x < kShadowColumns) return 0;
  const int colorX = registered ? x : x - kUnregisteredShift_px;
  return inSquare(n, colorX, y, width_px) ? kSquareDepth_mm : kWallDepth_mm;
}

}  // namespace armcap::testing
