// Regressions of the file-format writers found by the fuzz targets, named after the input.
#include <armcap/daemon/formats.h>

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>

#include "../../formats/format_test_support.h"

namespace {

using namespace armcap::daemon;
using armcap::test::formatErrorOf;

// fuzz_angles_csv, corpus/angles_csv/crash-appendFixed-stack-overflow: readAnglesCsv accepts
// 3.99e76; writing it back, appendFixed() copied snprintf's full length (81 characters) out
// of its 64-byte buffer: a stack-buffer-overflow, and a truncated number in the file.
TEST(FormatsRegression, HugeAnglesAreWrittenWhole) {
  AngleTable table;
  table.time_s = {0.0, 1.0};
  table.angles_deg = {{1.0, -4e76, 3.0, 1e300}, {-1e60, 0.5, -0.0, 2.0}};
  std::ostringstream out;
  writeAnglesCsv(out, table);
  std::istringstream in(out.str());
  const AngleTable back = readAnglesCsv(in, "huge.csv");
  ASSERT_EQ(back.time_s.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i)
    for (std::size_t j = 0; j < 4; ++j)
      EXPECT_NEAR(back.angles_deg[i][j], table.angles_deg[i][j],
                  1e-12 * std::fabs(table.angles_deg[i][j]) + 1e-4)  // 4 decimals in the file
          << "row " << i << " joint " << j;
  // 1e300 printed with %.4f: all 301 integer digits (exact binary value) and 4 decimals.
  const std::string text = out.str();
  const std::size_t at = text.find(",1000000000000000052504760255204420248704");
  ASSERT_NE(at, std::string::npos);
  EXPECT_EQ(text.find('\n', at) - (at + 1), 301u + 1u + 4u);
}

// The TRC writer shares appendFixed (positions in mm, 4 decimals).
TEST(FormatsRegression, HugeTrcPositionsAreWrittenWhole) {
  MarkerTable table;
  table.dataRate_Hz = 30;
  table.names = {"hand"};
  table.time_s = {0.0};
  table.positions_m = {{{1e70, -2.5, 3.0}}};
  std::ostringstream out;
  writeTrc(out, table, "huge.trc");
  std::istringstream in(out.str());
  const MarkerTable back = readTrc(in, "huge.trc");
  ASSERT_EQ(back.frameCount(), 1u);
  EXPECT_NEAR(back.positions_m[0][0].x / 1e70, 1.0, 1e-12);
  EXPECT_NEAR(back.positions_m[0][0].y, -2.5, 1e-9);
}

// fuzz_trc, corpus/trc/crash-name-with-tab-in-csv-trc: a comma-separated TRC may name a
// marker "boite_avant_dr\toit"; writeTrc wrote it into its tab-separated names row, and the
// file it wrote read back with one marker more per tab (or failed: "header says 51 markers
// but the names line has 49"). It now refuses such a name.
TEST(FormatsRegression, TrcWriterRefusesNamesThatWouldShiftColumns) {
  const std::string csvTrc =
      "PathFileType,4,(X/Y/Z),m.trc\n"
      "DataRate,CameraRate,NumFrames,NumMarkers,Units,OrigDataRate,OrigDataStartFrame,"
      "OrigNumFrames\n30,30,1,2,mm,30,1,1\n"
      "Frame#,Time,left\thand,,,elbow,,\n,,X1,Y1,Z1,X2,Y2,Z2\n\n1,0,1,2,3,4,5,6\n";
  std::istringstream in(csvTrc);
  MarkerTable table = readTrc(in, "tab.trc");
  ASSERT_EQ(table.names.size(), 2u);
  EXPECT_EQ(table.names[0], "left\thand");
  std::ostringstream out;
  try {
    writeTrc(out, table, "tab.trc");
    ADD_FAILURE() << "writeTrc accepted a marker name with a tab";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("marker name 'left\thand'"), std::string::npos)
        << e.what();
  }
  // Renamed, the same table round-trips with both markers in their columns.
  table.names[0] = "left hand";
  std::ostringstream fixed;
  writeTrc(fixed, table, "tab.trc");
  std::istringstream again(fixed.str());
  const MarkerTable back = readTrc(again, "tab.trc");
  ASSERT_EQ(back.names.size(), 2u);
  EXPECT_NEAR(back.positions_m[1][0].x, 0.004, 1e-12);  // elbow X = 4 mm
}

// fuzz_trc and fuzz_vicon_csv, corpus/{trc,vicon_csv}/crash-empty-name-slot: the names row
// "a, , c" (marker 2's name slot empty) was read as the two markers a and c, and c was given
// marker 2's columns 6-8 (and, in a Vicon CSV, marker 2's unit): silently wrong positions,
// or "field 9 is beyond the last marker's Z" for a row that was fine. Now it is an error
// naming the line and column, and so is a name outside a marker's first column.
TEST(FormatsRegression, TrcEmptyMarkerNameSlotIsAnErrorAtItsColumn) {
  auto read = [](std::istream& in, const std::string& name) { readTrc(in, name); };
  const std::string head =
      "PathFileType\t4\t(X/Y/Z)\tm.trc\n"
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n30\t30\t1\t2\tmm\n";
  const std::string axes = "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\tX3\tY3\tZ3\n\n";
  EXPECT_EQ(formatErrorOf(read, head + "Frame#\tTime\ta\t\t\t\t\t\tc\t\t\n" + axes +
                                    "1\t0\t1\t2\t3\t4\t5\t6\n"),
            "bad.file:4: marker 2 (column 6) has no name but 'c' (column 9) follows it: "
            "name it, or delete its three columns from every row");
  EXPECT_EQ(formatErrorOf(
                read, head + "Frame#\tTime\ta\tc\t\t\t\t\n" + axes + "1\t0\t1\t2\t3\t4\t5\t6\n"),
            "bad.file:4: marker name 'c' is in column 4, not in a marker's first column "
            "(3, 6, 9, ...): the names row is shifted");
  // Empty slots after the last name are padding (spreadsheets write trailing tabs): fine.
  std::istringstream padded(head + "Frame#\tTime\ta\t\t\tc\t\t\t\t\t\t\t\n" + axes +
                            "1\t0\t1\t2\t3\t4\t5\t6\n");
  const MarkerTable t = readTrc(padded, "padded.trc");
  ASSERT_EQ(t.names.size(), 2u);
  EXPECT_EQ(t.names[1], "c");
  EXPECT_NEAR(t.positions_m[1][0].x, 0.004, 1e-15);  // c's X is column 6: 4 mm
}

TEST(FormatsRegression, ViconEmptyMarkerNameSlotIsAnErrorAtItsColumn) {
  auto read = [](std::istream& in, const std::string& name) { readViconCsv(in, name); };
  const std::string tail =
      "Frame,Sub Frame,X,Y,Z,X,Y,Z,X,Y,Z\r\n,,mm,mm,mm,m,m,m,mm,mm,mm\r\n"
      "1,0,1,2,3,4,5,6,7,8,9\r\n";
  EXPECT_EQ(formatErrorOf(read, "Trajectories\r\n100\r\n,,S:a,,,,,,S:c,,\r\n" + tail),
            "bad.file:3: marker 2 (column 6) has no name but 'S:c' (column 9) follows it: "
            "name it, or delete its three columns from every row");
  // Named, the same file gives c its own columns and unit (7 mm, not marker 2's 4 m).
  std::istringstream named("Trajectories\r\n100\r\n,,S:a,,,S:b,,,S:c,,\r\n" + tail);
  const MarkerTable t = readViconCsv(named, "named.csv");
  ASSERT_EQ(t.names.size(), 3u);
  EXPECT_NEAR(t.positions_m[2][0].x, 0.007, 1e-15);
  EXPECT_NEAR(t.positions_m[1][0].x, 4.0, 1e-15);
}

}  // namespace
