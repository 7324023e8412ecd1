// Writes fakenect dumps (libfreenect's replay format, README.fakenect) as a Kinect for Xbox
// 360 and fakenect-record would have made them: INDEX.txt, r-<host s>-<ticks>.ppm (RGB,
// "P6 640 480 255" header), d-<host s>-<ticks>.pgm (raw 11-bit depth in the IR camera's
// view, host byte order, "P5 640 480 65535" header) and a-<host s>-<ticks>.dump (a
// freenect_raw_tilt_state) after each colour frame. Device ticks count the Kinect's 60 MHz
// clock in 32 bits and start half a second before their wrap; host seconds pace the replay.
//
// Test support, not a user's tool: someone with a Kinect records with fakenect-record; the
// dumps here let the freenect backend run through the real libfreenect interface without one.
#pragma once

#include <armcap/hal/result.h>

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace armcap::test {

/// One colour image and its registered depth, as a recording holds them.
struct DumpFrame {
  double colorTime_s = 0;
  std::string colorPng;           ///< 8-bit colour PNG, 640x480
  std::optional<double> depthTime_s;
  std::string depthPng;           ///< 16-bit depth PNG registered to colour
};

struct DumpSource {
  std::vector<DumpFrame> frames;  ///< increasing colour times
  double depthFactor = 1000;      ///< depth units per metre of the PNGs
  double fx = 525, fy = 525, cx = 319.5, cy = 239.5;  ///< the colour camera
  std::array<double, 3> gravity_C{0, 1, 0};  ///< the camera at rest, from its mounting
};

struct DumpOptions {
  /// From this colour time on, the camera is pitched (about its x axis, up positive) by
  /// pitchChange_deg more: the accelerometer's states change there.
  std::optional<double> pitchChangeAt_s;
  double pitchChange_deg = 0;
  /// The same for a roll about the camera's optical axis (z).
  std::optional<double> rollChangeAt_s;
  double rollChange_deg = 0;
};

/// A recording directory (hal/recording.md) as a dump source: every colour frame with the depth
/// frame hal/recording.md pairs with it, camera.json's intrinsics and depth factor, and gravity
/// from its body_from_camera (the body's Y is up) or level without one.
hal::Result<DumpSource> sourceFromRecording(const std::string& directory);

/// The same colour/depth pair repeated at rate_Hz for the given number of frames (a single
/// frame as a stream: a still scene), level camera.
DumpSource sourceFromFrame(const std::string& colorPng, const std::string& depthPng,
                           double depthFactor, int frames, double rate_Hz = 30);

/// Writes the dump into directory (created; must not hold an INDEX.txt yet).
hal::Status writeFakenectDump(const DumpSource& source, const std::string& directory,
                              const DumpOptions& options = {});

/// The gravity direction rotated by pitch_deg about the camera's x axis (the camera
/// pitched up by that much sees gravity lean towards -z).
std::array<double, 3> pitched(const std::array<double, 3>& gravity_C, double pitch_deg);
/// The gravity direction rotated by roll_deg about the camera's optical axis (z).
std::array<double, 3> rolled(const std::array<double, 3>& gravity_C, double roll_deg);

}  // namespace armcap::test
