// Regressions of the file-format writers found by the fuzz targets, named after the input.
#include <armcap/daemon/formats.h>

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>

namespace {

using namespace armcap::daemon;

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

}  // namespace
