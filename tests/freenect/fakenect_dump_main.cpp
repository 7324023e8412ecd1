// fakenect-dump: writes a fakenect dump from a recording directory or one real frame
// (tests/freenect/fakenect_dump.h). Test support for the fakenect tests.
//
//   fakenect-dump --recording DIR --out DUMP [--pitch-change AT_S DEG] [--roll-change AT_S DEG]
//   fakenect-dump --frame COLOR.png DEPTH.png DEPTH_FACTOR FRAMES [--rate HZ] --out DUMP
#include "fakenect_dump.h"

#include <cstdio>
#include <cstdlib>
#include <string>

int main(int argc, char** argv) {
  using namespace armcap;
  std::string recording, color, depth, out;
  double depthFactor = 1000;
  double rate_Hz = 30;
  int frames = 0;
  test::DumpOptions options;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--recording" && i + 1 < argc) {
      recording = argv[++i];
    } else if (a == "--frame" && i + 4 < argc) {
      color = argv[++i];
      depth = argv[++i];
      depthFactor = std::atof(argv[++i]);
      frames = std::atoi(argv[++i]);
    } else if (a == "--out" && i + 1 < argc) {
      out = argv[++i];
    } else if (a == "--roll-change" && i + 2 < argc) {
      options.rollChangeAt_s = std::atof(argv[++i]);
      options.rollChange_deg = std::atof(argv[++i]);
    } else if (a == "--rate" && i + 1 < argc) {
      rate_Hz = std::atof(argv[++i]);
    } else if (a == "--pitch-change" && i + 2 < argc) {
      options.pitchChangeAt_s = std::atof(argv[++i]);
      options.pitchChange_deg = std::atof(argv[++i]);
    } else {
      std::fprintf(stderr, "fakenect-dump: unknown or incomplete argument %s\n", a.c_str());
      return 2;
    }
  }
  if (out.empty() || recording.empty() == color.empty()) {
    std::fprintf(stderr, "fakenect-dump: give --out and one of --recording or --frame\n");
    return 2;
  }
  test::DumpSource source;
  if (!recording.empty()) {
    auto read = test::sourceFromRecording(recording);
    if (!read) {
      std::fprintf(stderr, "fakenect-dump: %s\n", read.status().message().c_str());
      return 1;
    }
    source = read.value();
  } else {
    source = test::sourceFromFrame(color, depth, depthFactor, frames, rate_Hz);
  }
  if (hal::Status s = test::writeFakenectDump(source, out, options); !s) {
    std::fprintf(stderr, "fakenect-dump: %s\n", s.message().c_str());
    return 1;
  }
  std::printf("fakenect-dump: %zu frames into %s\n", source.frames.size(), out.c_str());
  return 0;
}
