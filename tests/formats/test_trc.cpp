// Unit tests of the marker file formats: OpenSim TRC (real pyomeca fixture, round trip,
// malformed files) and the Vicon Nexus CSV export.
#include <armcap/daemon/formats.h>

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>

#include "format_test_support.h"

namespace {

using armcap::algo::isMissing;
using armcap::algo::kMissingVec3;
using armcap::algo::Vec3;
using armcap::daemon::FormatError;
using armcap::daemon::MarkerTable;
using armcap::daemon::readTrc;
using armcap::daemon::readViconCsv;
using armcap::daemon::writeTrc;

using armcap::test::formatErrorOf;
const std::string& kDataDir = armcap::test::kPyomecaDir;

const char* kSmallTrc =
    "PathFileType\t4\t(X/Y/Z)\tsmall.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
    "OrigNumFrames\n"
    "30.00\t30.00\t2\t2\tmm\t30.00\t1\t2\n"
    "Frame#\tTime\tshoulder\t\t\telbow\t\t\n"
    "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
    "\n";

TEST(Trc, ReadsThePyomecaFixtureWithItsRealFrameCount) {
  const MarkerTable t = readTrc(kDataDir + "/markers.trc");
  // The header claims 652 frames; the file holds 93 rows (0-0.92 s): the rows win.
  EXPECT_EQ(t.headerFrameCount, 652u);
  ASSERT_EQ(t.frameCount(), 93u);
  EXPECT_DOUBLE_EQ(t.dataRate_Hz, 100.0);
  ASSERT_EQ(t.names.size(), 51u);
  EXPECT_EQ(t.names.front(), "ASISl");
  EXPECT_EQ(t.names.back(), "boite_arriere_gauche");
  EXPECT_DOUBLE_EQ(t.time_s[1], 0.01);
  EXPECT_DOUBLE_EQ(t.time_s[92], 0.92);
  // First row: ASISl = (733.7041, 80.9832, 191.8668) mm; last row, last marker's Z 229.8264.
  EXPECT_NEAR(t.positions_m[0][0].x, 0.7337041, 1e-12);
  EXPECT_NEAR(t.positions_m[0][0].y, 0.0809832, 1e-12);
  EXPECT_NEAR(t.positions_m[0][0].z, 0.1918668, 1e-12);
  EXPECT_NEAR(t.positions_m[50][92].z, 0.2298264, 1e-12);
  EXPECT_NE(t.indexOf("ACRO_tip"), MarkerTable::npos);
  EXPECT_EQ(t.indexOf("nonexistent"), MarkerTable::npos);
}

TEST(Trc, WritesTheOpenSimLayoutExactly) {
  MarkerTable t;
  t.dataRate_Hz = 30.0;
  t.names = {"shoulder", "elbow"};
  t.time_s = {1.5, 1.5 + 1.0 / 30.0};
  t.positions_m = {{{0.1, -0.2, 0.0003}, {0.1, -0.2, 0.0}}, {{1.0, 2.0, 3.0}, kMissingVec3}};
  std::ostringstream out;
  writeTrc(out, t, "small.trc");
  const std::string expected = std::string(kSmallTrc) +
                               "1\t1.500000\t100.0000\t-200.0000\t0.3000\t1000.0000\t2000.0000\t"
                               "3000.0000\n"
                               "2\t1.533333\t100.0000\t-200.0000\t0.0000\t\t\t\n";
  EXPECT_EQ(out.str(), expected);
}

TEST(Trc, RoundTripKeepsValuesAndMissingSamples) {
  MarkerTable t;
  t.dataRate_Hz = 30.0;
  t.names = {"shoulder", "elbow", "hand"};
  for (int i = 0; i < 50; ++i) {
    t.time_s.push_back(12.0 + i / 30.0);
    for (int m = 0; m < 3; ++m) {
      t.positions_m.resize(3);
      t.positions_m[m].push_back({0.1 * m + 0.01 * std::sin(i), -0.3 * m, 1.5 + 1e-4 * i});
    }
  }
  t.positions_m[1][7] = kMissingVec3;
  t.positions_m[2][49] = kMissingVec3;
  const std::string path = ::testing::TempDir() + "/roundtrip.trc";
  writeTrc(path, t);
  const MarkerTable back = readTrc(path);
  ASSERT_EQ(back.frameCount(), 50u);
  EXPECT_EQ(back.headerFrameCount, 50u);
  EXPECT_EQ(back.names, t.names);
  for (int m = 0; m < 3; ++m) {
    for (int i = 0; i < 50; ++i) {
      const Vec3& a = t.positions_m[m][i];
      const Vec3& b = back.positions_m[m][i];
      ASSERT_EQ(isMissing(a), isMissing(b)) << "m=" << m << " i=" << i;
      if (isMissing(a)) continue;
      // 4 decimals in mm: 0.05 µm rounding.
      EXPECT_NEAR(a.x, b.x, 5.1e-8);
      EXPECT_NEAR(a.y, b.y, 5.1e-8);
      EXPECT_NEAR(a.z, b.z, 5.1e-8);
    }
    EXPECT_NEAR(back.time_s[49], 12.0 + 49 / 30.0, 5e-7);
  }
}

TEST(Trc, MalformedFilesGiveOneClearError) {
  auto read = [](std::istream& in, const std::string& name) { readTrc(in, name); };
  const std::string good = kSmallTrc;
  EXPECT_EQ(formatErrorOf(read, good + "1\t0\t1\t2\t3\t4\t5\t6\n"), "");

  EXPECT_EQ(formatErrorOf(read, "Frame#\tTime\n"),
            "bad.file:1: not a TRC file: the first line must start with 'PathFileType'");
  EXPECT_EQ(formatErrorOf(read, ""),
            "bad.file: not a TRC file: the first line must start with 'PathFileType'");
  EXPECT_EQ(formatErrorOf(read, good + "1\t0\t1\t2\t3\t4\n"),
            "bad.file:7: row has 6 fields, expected 8 (2 + 3 x 2 markers): truncated line?");
  EXPECT_EQ(formatErrorOf(read, good + "1\t0\t1\t2\t3\t4\t5\t6\n2\t0.03\t1\tabc\t3\t4\t5\t6\n"),
            "bad.file:8: marker 'shoulder' Y: 'abc' is not a number");
  EXPECT_EQ(formatErrorOf(read, good + "1\t\t1\t2\t3\t4\t5\t6\n"),
            "bad.file:7: column 'Time': empty or NaN where a number is required");
  EXPECT_EQ(formatErrorOf(read, good + "1\t0\t1\t2\t3\t4\t5\t6\t7\n"),
            "bad.file:7: field 9 is beyond the last marker's Z");
  EXPECT_EQ(formatErrorOf(read, "PathFileType\t4\n"),
            "bad.file:1: truncated TRC header: no DataRate/NumFrames line");
  std::string inches = good;
  inches.replace(inches.find("\tmm\t"), 4, "\tin\t");
  EXPECT_EQ(formatErrorOf(read, inches),
            "bad.file:3: unknown length unit 'in' (expected mm, cm or m)");
  std::string threeMarkers = good;
  threeMarkers.replace(threeMarkers.find("\t2\t2\tmm"), 7, "\t2\t3\tmm");
  EXPECT_EQ(formatErrorOf(read, threeMarkers),
            "bad.file:4: header says 3 markers but the names line has 2");
  EXPECT_THROW(readTrc("/nonexistent/markers.trc"), FormatError);
}

TEST(Trc, EmptyFieldMakesTheWholeMarkerMissing) {
  std::istringstream in(std::string(kSmallTrc) + "1\t0\t1\t\t3\t4\t5\t6\n");
  const MarkerTable t = readTrc(in, "partial.trc");
  EXPECT_TRUE(isMissing(t.positions_m[0][0]));
  EXPECT_NEAR(t.positions_m[1][0].z, 0.006, 1e-15);
}

TEST(ViconCsv, ReadsTheFullPyomecaTrial) {
  const MarkerTable t = readViconCsv(kDataDir + "/markers.csv");
  ASSERT_EQ(t.frameCount(), 580u);  // frames 1-580, 5.8 s
  EXPECT_DOUBLE_EQ(t.dataRate_Hz, 100.0);
  ASSERT_EQ(t.names.size(), 51u);
  EXPECT_EQ(t.names.front(), "boite:gauche_ext");
  EXPECT_DOUBLE_EQ(t.time_s.front(), 0.0);
  EXPECT_DOUBLE_EQ(t.time_s.back(), 5.79);       // t = (frame - 1) / 100, as in the C3D
  const std::size_t epicl = t.indexOf("EPICl");  // "Daphnee:EPICl" without the subject
  ASSERT_NE(epicl, MarkerTable::npos);
  EXPECT_EQ(t.names[epicl], "Daphnee:EPICl");
  EXPECT_NEAR(t.positions_m[epicl][0].x, 0.683795, 1e-12);
  EXPECT_NEAR(t.positions_m[epicl][579].z, 0.339848, 1e-12);
  // Empty cells are missing samples: STYLu is occluded in 29 frames, from frame 138.
  const std::size_t stylu = t.indexOf("STYLu");
  ASSERT_NE(stylu, MarkerTable::npos);
  int missing = 0;
  for (const Vec3& p : t.positions_m[stylu]) missing += isMissing(p) ? 1 : 0;
  EXPECT_EQ(missing, 29);
  EXPECT_TRUE(isMissing(t.positions_m[stylu][137]));
  EXPECT_FALSE(isMissing(t.positions_m[stylu][136]));
}

TEST(ViconCsv, MalformedFilesGiveOneClearError) {
  auto read = [](std::istream& in, const std::string& name) { readViconCsv(in, name); };
  const std::string head =
      "Trajectories\r\n100\r\n,,S:a,,,S:b,,\r\nFrame,Sub Frame,X,Y,Z,X,Y,Z\r\n"
      ",,mm,mm,mm,mm,mm,mm\r\n";
  EXPECT_EQ(formatErrorOf(read, head + "1,0,1,2,3,4,5,6\r\n"), "");
  EXPECT_EQ(formatErrorOf(read, "Devices\n1000\n"),
            "bad.file:2: no 'Trajectories' section: not a Vicon Nexus CSV export");
  EXPECT_EQ(formatErrorOf(read, head + "1,0,1,2,3,4,5\r\n"),
            "bad.file:6: row has 7 fields, expected 8 (2 + 3 x 2 markers): truncated line?");
  EXPECT_EQ(formatErrorOf(read, head + "1,0,1,2,3,4,5,x6\r\n"),
            "bad.file:6: marker 'S:b' Z: 'x6' is not a number");
  EXPECT_EQ(formatErrorOf(read, "Trajectories\nfast\n"),
            "bad.file:2: rate: 'fast' is not a number");
  std::istringstream blankEnds(head + "1,0,1,2,3,4,5,6\r\n,,,\r\nModel Outputs\r\n");
  EXPECT_EQ(readViconCsv(blankEnds, "x.csv").frameCount(), 1u);  // the block ends at a blank
}

}  // namespace
