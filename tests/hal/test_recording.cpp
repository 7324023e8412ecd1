// The recording format (hal/recording.md): index files, camera.json, subject.json, pairing.
#include <armcap/hal/recording.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <random>
#include <tuple>

#include "test_support.h"

namespace armcap::hal {
namespace {

using test::TempDir;
using test::writeText;

TEST(RecordingIndex, SkipsCommentsAndBlankLinesAndKeepsLineNumbers) {
  TempDir dir;
  writeText(
      dir / "rgb.txt",
      "# color images\n# timestamp filename\n\n1305031102.175304 rgb/1305031102.175304.png\r\n"
      "  \t\n1305031102.211214\trgb/1305031102.211214.png\n");
  Result<std::vector<IndexEntry>> entries = readIndexFile(dir / "rgb.txt", "rgb.txt");
  ASSERT_TRUE(entries) << entries.status().message();
  ASSERT_EQ(entries->size(), 2u);
  EXPECT_DOUBLE_EQ(entries.value()[0].timestamp_s, 1305031102.175304);
  EXPECT_EQ(entries.value()[0].path, "rgb/1305031102.175304.png");  // the \r is gone
  EXPECT_EQ(entries.value()[0].line, 4);
  EXPECT_EQ(entries.value()[1].line, 6);
  EXPECT_EQ(entries.value()[1].path, "rgb/1305031102.211214.png");
}

struct BadIndex {
  const char* text;
  const char* expected;  // the whole one-line message
};

TEST(RecordingIndex, EveryMalformedLineIsOneMessageWithFileAndLine) {
  const BadIndex cases[] = {
      {"0.0 rgb/a.png\n0.1\n",
       "rgb.txt:2: expected \"<timestamp_s> <path>\", found 1 field "
       "(truncated line?)"},
      {"0.0 rgb/a.png extra\n", "rgb.txt:1: expected \"<timestamp_s> <path>\", found 3 fields"},
      {"# c\n0.0x rgb/a.png\n", "rgb.txt:2: timestamp \"0.0x\" is not a decimal number of seconds"},
      {"nan rgb/a.png\n", "rgb.txt:1: timestamp \"nan\" is not a decimal number of seconds"},
      {"1.0 rgb/a.png\n1.0 rgb/b.png\n",
       "rgb.txt:2: timestamp 1.0 s does not increase (line 1 has 1.000000 s)"},
      {"1.0 rgb/a.png\n\n0.5 rgb/b.png\n",
       "rgb.txt:3: timestamp 0.5 s does not increase (line 1 has 1.000000 s)"},
      {"1.0 /etc/passwd\n",
       "rgb.txt:1: path \"/etc/passwd\" must be relative to the recording directory"},
  };
  for (const BadIndex& c : cases) {
    TempDir dir;
    writeText(dir / "rgb.txt", c.text);
    Result<std::vector<IndexEntry>> entries = readIndexFile(dir / "rgb.txt", "rgb.txt");
    ASSERT_FALSE(entries) << c.text;
    EXPECT_EQ(entries.status().code(), ErrorCode::InvalidArgument);
    EXPECT_EQ(entries.status().message(), c.expected);
  }
  TempDir dir;
  const char garbledText[] = "1.0 rgb/a.png\n2.0 rg\0b.png\n";
  writeText(dir / "rgb.txt", std::string(garbledText, sizeof garbledText - 1));
  Result<std::vector<IndexEntry>> garbled = readIndexFile(dir / "rgb.txt", "rgb.txt");
  ASSERT_FALSE(garbled);
  EXPECT_EQ(garbled.status().message(), "rgb.txt:2: garbled line (contains a NUL byte)");
}

TEST(GravityFile, ReadsReadingsNormalisedAndRefusesBadLines) {
  TempDir dir;
  writeText(dir / "gravity.txt", "# timestamp gx gy gz\n0.5 0 0.94 -0.342\n\n0.6 0 1.2 0\n");
  Result<std::vector<GravityEntry>> good = readGravityFile(dir / "gravity.txt");
  ASSERT_TRUE(good) << good.status().message();
  ASSERT_EQ(good.value().size(), 2u);
  EXPECT_EQ(good.value()[0].line, 2);
  const double n = std::hypot(0.94, 0.342);
  EXPECT_NEAR(good.value()[0].down_C[1], 0.94 / n, 1e-12);
  EXPECT_NEAR(good.value()[0].down_C[2], -0.342 / n, 1e-12);
  EXPECT_EQ(good.value()[1].line, 4);
  EXPECT_NEAR(good.value()[1].down_C[1], 1.0, 1e-12);
  const std::pair<const char*, const char*> cases[] = {
      {"0.5 0 1\n", "gravity.txt:1: expected \"<timestamp_s> <gx> <gy> <gz>\", found 3 fields"},
      {"0.5 0 1 x\n", "gravity.txt:1: gx gy gz must be decimal numbers"},
      {"t 0 1 0\n", "gravity.txt:1: timestamp \"t\" is not a decimal number of seconds"},
      {"0.5 0 0.1 0\n", "gravity.txt:1: gravity vector of length 0.100000 (a unit vector is expected)"},
      {"0.5 0 1 0\n0.5 0 1 0\n",
       "gravity.txt:2: timestamp 0.5 s does not increase (line 1 has 0.500000 s)"},
  };
  for (const auto& [text, expected] : cases) {
    TempDir bad;
    writeText(bad / "gravity.txt", text);
    Result<std::vector<GravityEntry>> read = readGravityFile(bad / "gravity.txt");
    ASSERT_FALSE(read) << text;
    EXPECT_EQ(read.status().message(), expected);
  }
}

TEST(RecordingIndex, MissingFileIsNotFound) {
  Result<std::vector<IndexEntry>> entries = readIndexFile("/nonexistent/rgb.txt", "rgb.txt");
  ASSERT_FALSE(entries);
  EXPECT_EQ(entries.status().code(), ErrorCode::NotFound);
}

TEST(CameraJson, ReadsTheSpecExample) {
  TempDir dir;
  writeText(dir / "camera.json", R"json({
  "width": 640, "height": 480,
  "fx": 525.0, "fy": 526.0, "cx": 319.5, "cy": 239.5,
  "depth_factor": 5000,
  "body_from_camera": [[1,0,0],[0,-1,0],[0,0,-1]],
  "device": "Kinect for Xbox 360 (PS1080)",
  "some_future_key": true
})json");
  Result<CameraInfo> camera = readCameraJson(dir / "camera.json");
  ASSERT_TRUE(camera) << camera.status().message();
  EXPECT_EQ(camera->intrinsics.width, 640);
  EXPECT_EQ(camera->intrinsics.height, 480);
  EXPECT_DOUBLE_EQ(camera->intrinsics.fy, 526.0);
  EXPECT_DOUBLE_EQ(camera->intrinsics.cy, 239.5);
  EXPECT_DOUBLE_EQ(camera->depthFactor, 5000);
  EXPECT_EQ(camera->device, "Kinect for Xbox 360 (PS1080)");
  EXPECT_EQ(camera->backend, "replay");
  ASSERT_TRUE(camera->bodyFromCamera.has_value());
  const std::array<double, 9> expected{1, 0, 0, 0, -1, 0, 0, 0, -1};
  EXPECT_EQ(*camera->bodyFromCamera, expected);
}

TEST(CameraJson, RoundTripsThroughTheWriter) {
  TempDir dir;
  CameraInfo camera;
  camera.intrinsics = {320, 240, 262.5, 263.0, 159.75, 119.5};
  camera.depthFactor = 1000;
  camera.device = "Asus Xtion";
  camera.bodyFromCamera = std::array<double, 9>{-1, 0, 0, 0, -1, 0, 0, 0, 1};
  ASSERT_TRUE(writeCameraJson(dir / "camera.json", camera));
  Result<CameraInfo> back = readCameraJson(dir / "camera.json");
  ASSERT_TRUE(back) << back.status().message();
  EXPECT_EQ(back->intrinsics.width, 320);
  EXPECT_EQ(back->intrinsics.height, 240);
  EXPECT_EQ(back->intrinsics.fx, 262.5);
  EXPECT_EQ(back->intrinsics.fy, 263.0);
  EXPECT_EQ(back->intrinsics.cx, 159.75);
  EXPECT_EQ(back->depthFactor, 1000);
  EXPECT_EQ(back->device, "Asus Xtion");
  EXPECT_EQ(*back->bodyFromCamera, *camera.bodyFromCamera);
}

TEST(CameraJson, WrittenLikeTheSpecExample) {
  TempDir dir;
  CameraInfo camera;
  camera.intrinsics = {640, 480, 525.0, 525.0, 319.5, 239.5};
  camera.depthFactor = 5000;
  camera.device = "Kinect for Xbox 360 (PS1080)";
  camera.bodyFromCamera = std::array<double, 9>{1, 0, 0, 0, -1, 0, 0, 0, -1};
  ASSERT_TRUE(writeCameraJson(dir / "camera.json", camera));
  EXPECT_EQ(test::readText(dir / "camera.json"),
            "{\n"
            "  \"width\": 640, \"height\": 480,\n"
            "  \"fx\": 525.0, \"fy\": 525.0, \"cx\": 319.5, \"cy\": 239.5,\n"
            "  \"depth_factor\": 5000.0,\n"
            "  \"body_from_camera\": [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],\n"
            "  \"device\": \"Kinect for Xbox 360 (PS1080)\"\n"
            "}\n");
  camera.intrinsics.fx = std::nan("");
  EXPECT_EQ(writeCameraJson(dir / "bad.json", camera).code(), ErrorCode::InvalidArgument);
}

TEST(CameraJson, EveryProblemNamesTheFileAndTheKey) {
  const std::pair<std::string, std::string> cases[] = {
      {R"({"width": 640, "height": 480, "fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5})",
       "missing required key \"depth_factor\""},
      {R"({"width": 640, "height": 480, "fx": "525", "fy": 525, "cx": 1, "cy": 1,
           "depth_factor": 5000})",
       "\"fx\" must be a number, found string"},
      {R"({"width": 640.5, "height": 480, "fx": 525, "fy": 525, "cx": 1, "cy": 1,
           "depth_factor": 5000})",
       "\"width\" must be a positive integer"},
      {R"({"width": 640, "height": 480, "fx": 525, "fy": 525, "cx": 1, "cy": 1,
           "depth_factor": 0})",
       "\"depth_factor\" must be > 0 (depth units per metre)"},
      {R"({"width": 640, "height": 480, "fx": 525, "fy": 525, "cx": 1, "cy": 1,
           "depth_factor": 5000, "body_from_camera": [[1,0,0],[0,1,0]]})",
       "\"body_from_camera\" must be a 3x3 array of numbers [[..],[..],[..]]"},
      {R"({"width": 640, "height": 480, "fx": 525, "fy": 525, "cx": 1, "cy": 1,
           "depth_factor": 5000, "body_from_camera": [[1,0,0],[0,2,0],[0,0,1]]})",
       "\"body_from_camera\" is not a rotation (rows not orthonormal)"},
      {R"({"width": 640, "height": 480, "fx": 525, "fy": 525, "cx": 1, "cy": 1,
           "depth_factor": 5000, "body_from_camera": [[1,0,0],[0,1,0],[0,0,-1]]})",
       "\"body_from_camera\" is a reflection (determinant -1), not a rotation"},
      {"[1, 2]", "expected a JSON object {...} at the top level"},
  };
  for (const auto& [text, what] : cases) {
    TempDir dir;
    writeText(dir / "camera.json", text);
    Result<CameraInfo> camera = readCameraJson(dir / "camera.json");
    ASSERT_FALSE(camera) << text;
    EXPECT_EQ(camera.status().message(), (dir / "camera.json") + ": " + what);
  }
  TempDir dir;
  writeText(dir / "camera.json", "{\n  \"width\": 640,\n  \"height\" 480\n}\n");
  Result<CameraInfo> broken = readCameraJson(dir / "camera.json");
  ASSERT_FALSE(broken);
  EXPECT_NE(broken.status().message().find("not valid JSON (parse error at line 3"),
            std::string::npos)
      << broken.status().message();
}

TEST(SubjectJson, ReadsAllFieldsAndTheirAbsence) {
  TempDir dir;
  writeText(dir / "subject.json",
            R"({"side": "right", "upper_arm_length_m": 0.30, "forearm_length_m": 0.35,
                "height_m": 1.80, "mass_kg": 80.0, "sex": "male"})");
  Result<SubjectInfo> full = readSubjectJson(dir / "subject.json");
  ASSERT_TRUE(full) << full.status().message();
  EXPECT_EQ(full->side, "right");
  EXPECT_DOUBLE_EQ(*full->upperArmLength_m, 0.30);
  EXPECT_DOUBLE_EQ(*full->forearmLength_m, 0.35);
  EXPECT_DOUBLE_EQ(*full->height_m, 1.80);
  EXPECT_DOUBLE_EQ(*full->mass_kg, 80.0);
  EXPECT_EQ(full->sex, "male");

  writeText(dir / "subject.json", R"({"side": "left"})");
  Result<SubjectInfo> partial = readSubjectJson(dir / "subject.json");
  ASSERT_TRUE(partial);
  EXPECT_EQ(partial->side, "left");
  EXPECT_FALSE(partial->upperArmLength_m.has_value());
  EXPECT_FALSE(partial->sex.has_value());

  SubjectInfo written;
  written.mass_kg = 62.5;
  written.sex = "female";
  ASSERT_TRUE(writeSubjectJson(dir / "subject.json", written));
  Result<SubjectInfo> back = readSubjectJson(dir / "subject.json");
  ASSERT_TRUE(back);
  EXPECT_EQ(*back->mass_kg, 62.5);
  EXPECT_EQ(back->sex, "female");
  EXPECT_FALSE(back->side.has_value());
}

TEST(SubjectJson, RejectsBadValues) {
  const std::pair<std::string, std::string> cases[] = {
      {R"({"side": "up"})", "\"side\" must be \"left\" or \"right\", found \"up\""},
      {R"({"mass_kg": -3})", "\"mass_kg\" must be > 0"},
      {R"({"height_m": "tall"})", "\"height_m\" must be a number, found string"},
      {R"({"sex": "m"})", "\"sex\" must be \"male\" or \"female\", found \"m\""},
  };
  for (const auto& [text, what] : cases) {
    TempDir dir;
    writeText(dir / "subject.json", text);
    Result<SubjectInfo> subject = readSubjectJson(dir / "subject.json");
    ASSERT_FALSE(subject) << text;
    EXPECT_EQ(subject.status().message(), (dir / "subject.json") + ": " + what);
  }
  EXPECT_EQ(readSubjectJson("/nonexistent/subject.json").status().code(), ErrorCode::NotFound);
}

// TUM's associate.py, transcribed literally (all pairs, sort, greedy), as the reference.
std::vector<FramePair> associateLikeTum(const std::vector<double>& a, const std::vector<double>& b,
                                        double maxDifference) {
  std::vector<std::tuple<double, std::size_t, std::size_t>> potential;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < b.size(); ++j)
      if (std::fabs(a[i] - b[j]) < maxDifference)
        potential.emplace_back(std::fabs(a[i] - b[j]), i, j);
  std::sort(potential.begin(), potential.end());
  std::vector<FramePair> pairs(a.size());
  std::vector<bool> usedB(b.size());
  for (std::size_t i = 0; i < a.size(); ++i) pairs[i].color = i;
  for (const auto& [d, i, j] : potential) {
    if (pairs[i].depth || usedB[j]) continue;
    pairs[i].depth = j;
    usedB[j] = true;
  }
  return pairs;
}

// hal/recording.md's rule in its own words, by brute force: the nearest depth frame strictly
// within the gap (ties: the earlier one), for each colour frame on its own.
std::vector<FramePair> nearestWithinGap(const std::vector<double>& color,
                                        const std::vector<double>& depth, double maxGap) {
  std::vector<FramePair> pairs(color.size());
  for (std::size_t i = 0; i < color.size(); ++i) {
    pairs[i].color = i;
    double best = maxGap;
    for (std::size_t j = 0; j < depth.size(); ++j)
      if (std::fabs(color[i] - depth[j]) < best) {
        best = std::fabs(color[i] - depth[j]);
        pairs[i].depth = j;
      }
  }
  return pairs;
}

TEST(Associate, EachColourFrameGetsItsNearestDepthFrameWithinTheGap) {
  // Colour 1.012's nearest depth frame is 1.005 (7 ms), also colour 1.000's (5 ms): both get
  // it (associate.py's greedy matching gave 1.012 the farther 1.025). Colour 2.0 has nothing
  // within 20 ms: kept with no depth.
  const std::vector<double> color{1.000, 1.012, 2.000};
  const std::vector<double> depth{1.005, 1.025, 2.020, 2.5};
  std::vector<FramePair> pairs = associateFrames(color, depth, 0.02);
  ASSERT_EQ(pairs.size(), 3u);
  EXPECT_EQ(pairs[0].depth, std::optional<std::size_t>(0));
  EXPECT_EQ(pairs[1].depth, std::optional<std::size_t>(0));
  EXPECT_FALSE(pairs[2].depth.has_value());  // 2.020 is 20 ms away: not < 0.02
  EXPECT_EQ(pairs[2].color, 2u);
  EXPECT_EQ(associateLikeTum(color, depth, 0.02)[1].depth, std::optional<std::size_t>(1));

  // The camera dropped the depth frame of colour 1.0333: the one left between the two colour
  // frames (16.7 / 16.6 ms away) serves both; associate.py left colour 1.0 without depth.
  const std::vector<double> droppedColor{1.0, 1.0333}, droppedDepth{1.0167};
  pairs = associateFrames(droppedColor, droppedDepth, 0.02);
  EXPECT_EQ(pairs[0].depth, std::optional<std::size_t>(0));
  EXPECT_EQ(pairs[1].depth, std::optional<std::size_t>(0));
  EXPECT_FALSE(associateLikeTum(droppedColor, droppedDepth, 0.02)[0].depth.has_value());

  // Equally near depth frames (7.8125 ms each side, exact in binary): the earlier one.
  pairs = associateFrames({1.0}, {0.9921875, 1.0078125}, 0.02);
  EXPECT_EQ(pairs[0].depth, std::optional<std::size_t>(0));
}

TEST(Associate, AgreesWithAssociatePyWhereNoDepthFrameIsContested) {
  std::mt19937 rng(7);
  std::normal_distribution<double> jitter(0, 0.004);
  std::uniform_real_distribution<double> unit(0, 1);
  std::vector<double> color, depth;
  double t = 1305031102.0;
  for (int i = 0; i < 600; ++i) {
    t += 1.0 / 30 + jitter(rng);
    if (unit(rng) < 0.08) continue;  // dropped colour frame
    color.push_back(t);
  }
  t = 1305031102.011;
  for (int i = 0; i < 600; ++i) {
    t += 1.0 / 30 + jitter(rng);
    if (unit(rng) < 0.08) continue;
    depth.push_back(t);
  }
  const std::vector<FramePair> fast = associateFrames(color, depth, 0.02);
  const std::vector<FramePair> spec = nearestWithinGap(color, depth, 0.02);
  const std::vector<FramePair> tum = associateLikeTum(color, depth, 0.02);
  ASSERT_EQ(fast.size(), color.size());
  ASSERT_EQ(tum.size(), color.size());
  // A depth frame is contested when it lies within the gap of two or more colour frames.
  std::vector<int> colourFramesNear(depth.size(), 0);
  for (double c : color)
    for (std::size_t j = 0; j < depth.size(); ++j)
      if (std::fabs(c - depth[j]) < 0.02) ++colourFramesNear[j];
  std::size_t paired = 0, uncontested = 0, differing = 0, pairedByTum = 0;
  for (std::size_t i = 0; i < fast.size(); ++i) {
    EXPECT_EQ(fast[i].depth, spec[i].depth) << "colour frame " << i;
    if (fast[i].depth) {
      ++paired;
      EXPECT_LT(std::fabs(color[i] - depth[*fast[i].depth]), 0.02);
    }
    if (tum[i].depth) ++pairedByTum;
    bool contested = false;
    for (std::size_t j = 0; j < depth.size(); ++j)
      contested = contested || (std::fabs(color[i] - depth[j]) < 0.02 && colourFramesNear[j] > 1);
    if (!contested) {
      ++uncontested;
      EXPECT_EQ(fast[i].depth, tum[i].depth) << "uncontested colour frame " << i;
    } else if (fast[i].depth != tum[i].depth) {
      ++differing;
    }
  }
  std::printf("%zu colour frames: %zu uncontested; %zu paired (associate.py %zu), %zu differ\n",
              color.size(), uncontested, paired, pairedByTum, differing);
  // With an 11 ms offset, 4 ms jitter and 8% drops most frames pair, not all; most depth
  // frames are uncontested, and where one is, the nearest rule pairs more than the greedy.
  EXPECT_GT(paired, fast.size() * 7 / 10);
  EXPECT_LT(paired, fast.size());
  EXPECT_GT(uncontested, fast.size() / 2);
  EXPECT_GT(differing, 0u);
  EXPECT_GT(paired, pairedByTum);
}

TEST(Associate, EmptyInputs) {
  EXPECT_TRUE(associateFrames({}, {1.0}, 0.02).empty());
  std::vector<FramePair> pairs = associateFrames({1.0, 2.0}, {}, 0.02);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_FALSE(pairs[0].depth || pairs[1].depth);
}

TEST(Timestamp, SixDecimalsAsTumWrites) {
  EXPECT_EQ(formatTimestamp(1305031102.175304), "1305031102.175304");
  EXPECT_EQ(formatTimestamp(0), "0.000000");
  EXPECT_EQ(formatTimestamp(1.0 / 3), "0.333333");
}

}  // namespace
}  // namespace armcap::hal
