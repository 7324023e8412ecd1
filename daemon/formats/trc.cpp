// Marker trajectory files: OpenSim TRC (read and write) and Vicon Nexus CSV (read).
#include <armcap/daemon/formats.h>

#include <cmath>
#include <map>
#include <ostream>

#include "text_io.h"

namespace armcap::daemon {
namespace {

using detail::LineReader;

/// Names at fields 2, 5, 8, ... of a names row (Frame#, Time, name, '', '', name, ...).
/// Marker m's data is columns 3m+3..3m+5 of every row, so the names must keep that layout:
/// skipping an empty slot gave the names after it the previous marker's columns (and, in a
/// Vicon CSV, its unit) without a word (fuzz_trc, fuzz_vicon_csv). An empty slot before a
/// name, or a name off a marker's first column, is an error; empty slots after the last
/// name are padding (trailing delimiters, which spreadsheets write).
std::vector<std::string> markerNames(const std::vector<std::string_view>& fields,
                                     const LineReader& reader) {
  std::vector<std::string> names;
  std::size_t firstUnnamed = 0;  // field of the first empty slot so far; 0 = none
  for (std::size_t i = 2; i < fields.size(); ++i) {
    if (fields[i].empty()) {
      if ((i - 2) % 3 == 0 && firstUnnamed == 0) firstUnnamed = i;
      continue;
    }
    const std::string name(fields[i]);
    const std::string column = "column " + std::to_string(i + 1);
    if ((i - 2) % 3 != 0) {
      reader.fail("marker name '" + name + "' is in " + column +
                  ", not in a marker's first column (3, 6, 9, ...): the names row is shifted");
    }
    if (firstUnnamed != 0) {
      reader.fail("marker " + std::to_string((firstUnnamed - 2) / 3 + 1) + " (column " +
                  std::to_string(firstUnnamed + 1) + ") has no name but '" + name + "' (" + column +
                  ") follows it: name it, or delete its three columns from every row");
    }
    names.push_back(name);
  }
  return names;
}

/// One data row: frame number, time (or none), then x y z per marker in file units.
/// Returns the frame number.
double readMarkerRow(const std::vector<std::string_view>& fields, const LineReader& reader,
                     std::size_t timeField, MarkerTable& table,
                     const std::vector<double>& metresPerUnit) {
  const std::size_t markerCount = table.names.size();
  const std::size_t expected = 2 + 3 * markerCount;
  if (fields.size() < expected) {
    reader.fail("row has " + std::to_string(fields.size()) + " fields, expected " +
                std::to_string(expected) + " (2 + 3 x " + std::to_string(markerCount) +
                " markers): truncated line?");
  }
  for (std::size_t i = expected; i < fields.size(); ++i) {
    if (!fields[i].empty()) {
      reader.fail("field " + std::to_string(i + 1) + " is beyond the last marker's Z");
    }
  }
  const double frame = detail::parseNumber(fields[0], reader, "frame number");
  if (timeField != 0) {
    table.time_s.push_back(detail::parseNumber(fields[timeField], reader, "column 'Time'"));
  }
  for (std::size_t m = 0; m < markerCount; ++m) {
    double xyz[3];
    bool missing = false;
    for (std::size_t axis = 0; axis < 3; ++axis) {
      const std::size_t f = 2 + 3 * m + axis;
      xyz[axis] = detail::parseOptionalNumber(
          fields[f], reader, "marker '" + table.names[m] + "' " + static_cast<char>('X' + axis));
      missing = missing || std::isnan(xyz[axis]);
    }
    const double s = metresPerUnit[m];
    table.positions_m[m].push_back(missing ? algo::kMissingVec3
                                           : algo::Vec3{xyz[0] * s, xyz[1] * s, xyz[2] * s});
  }
  return frame;
}

double metresPer(const std::string& unit, const LineReader& reader) {
  try {
    return unitToMetres(unit);
  } catch (const std::invalid_argument& e) {
    reader.fail(e.what());
  }
}

}  // namespace

std::size_t MarkerTable::indexOf(const std::string& name) const {
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return i;
  }
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::size_t colon = names[i].rfind(':');
    if (colon != std::string::npos && names[i].compare(colon + 1, std::string::npos, name) == 0) {
      return i;
    }
  }
  return npos;
}

MarkerTable readTrc(const std::string& path) {
  std::ifstream in = detail::openForReading(path);
  return readTrc(in, path);
}

MarkerTable readTrc(std::istream& in, const std::string& sourceName) {
  LineReader reader(in, sourceName);
  std::string line;
  if (!reader.next(line) || detail::trim(line).rfind("PathFileType", 0) != 0) {
    reader.fail("not a TRC file: the first line must start with 'PathFileType'");
  }
  const char delimiter = detail::detectDelimiter(line);

  // Lines 2 and 3: header keys and their values.
  std::string keysLine, valuesLine;
  if (!reader.next(keysLine)) reader.fail("truncated TRC header: no DataRate/NumFrames line");
  if (!reader.next(valuesLine)) reader.fail("truncated TRC header: no header values line");
  const auto keys = detail::splitFields(keysLine, delimiter);
  const auto values = detail::splitFields(valuesLine, delimiter);
  std::map<std::string, std::string, std::less<>> header;
  for (std::size_t i = 0; i < keys.size() && i < values.size(); ++i) {
    if (!keys[i].empty()) header[std::string(keys[i])] = std::string(values[i]);
  }
  for (const char* key : {"DataRate", "NumFrames", "NumMarkers", "Units"}) {
    if (header.find(key) == header.end()) {
      reader.fail(std::string("TRC header lacks '") + key + "' (line 2 keys, line 3 values)");
    }
  }
  MarkerTable table;
  table.dataRate_Hz = detail::parseNumber(header["DataRate"], reader, "DataRate");
  table.headerFrameCount = detail::parseCount(header["NumFrames"], reader, "NumFrames");
  const std::size_t markerCount = detail::parseCount(header["NumMarkers"], reader, "NumMarkers");
  const double metres = metresPer(header["Units"], reader);

  // Line 4: Frame#, Time, names; line 5: X1 Y1 Z1 ...
  std::string namesLine, axesLine;
  if (!reader.next(namesLine)) reader.fail("truncated TRC header: no marker names line");
  const auto nameFields = detail::splitFields(namesLine, delimiter);
  if (nameFields.size() < 2 || nameFields[0] != "Frame#") {
    reader.fail("marker names line must start with 'Frame#' and 'Time'");
  }
  table.names = markerNames(nameFields, reader);
  if (table.names.size() != markerCount) {
    reader.fail("header says " + std::to_string(markerCount) + " markers but the names line has " +
                std::to_string(table.names.size()));
  }
  if (!reader.next(axesLine)) reader.fail("truncated TRC header: no X1/Y1/Z1 line");
  table.positions_m.resize(table.names.size());
  const std::vector<double> metresPerUnit(table.names.size(), metres);

  // Data rows; blank lines (the customary one after the header, trailing ones) are skipped.
  while (reader.next(line)) {
    const auto fields = detail::splitFields(line, delimiter);
    if (detail::allEmpty(fields)) continue;
    readMarkerRow(fields, reader, 1, table, metresPerUnit);
  }
  return table;
}

void writeTrc(const std::string& path, const MarkerTable& table) {
  std::ofstream out = detail::openForWriting(path);
  const std::size_t slash = path.find_last_of('/');
  writeTrc(out, table, slash == std::string::npos ? path : path.substr(slash + 1));
  detail::checkWritten(out, path);
}

void writeTrc(std::ostream& out, const MarkerTable& table, const std::string& fileName) {
  if (table.positions_m.size() != table.names.size()) {
    throw std::invalid_argument("writeTrc: names and positions_m differ in size");
  }
  for (const auto& series : table.positions_m) {
    if (series.size() != table.time_s.size()) {
      throw std::invalid_argument("writeTrc: a marker series does not match time_s in size");
    }
  }
  // The names row is tab-separated: a name with a tab or line break (a comma-separated TRC
  // may hold one) would shift every column after it (fuzz_trc), an empty one would vanish.
  for (const std::string& name : table.names) {
    if (name.empty() || name.find_first_of("\t\r\n") != std::string::npos) {
      throw std::invalid_argument("writeTrc: marker name '" + name +
                                  "' is empty or holds a tab or line break");
    }
  }
  const std::size_t frames = table.time_s.size();
  std::string rate;
  detail::appendFixed(rate, table.dataRate_Hz, 2);
  out << "PathFileType\t4\t(X/Y/Z)\t" << fileName << "\n";
  out << "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
         "OrigDataStartFrame\tOrigNumFrames\n";
  out << rate << '\t' << rate << '\t' << frames << '\t' << table.names.size() << "\tmm\t" << rate
      << "\t1\t" << frames << "\n";
  out << "Frame#\tTime";
  for (const std::string& name : table.names) out << '\t' << name << "\t\t";
  out << "\n\t";
  for (std::size_t m = 1; m <= table.names.size(); ++m) {
    out << "\tX" << m << "\tY" << m << "\tZ" << m;
  }
  out << "\n\n";
  constexpr double kMillimetresPerMetre = 1000.0;
  std::string row;
  for (std::size_t i = 0; i < frames; ++i) {
    row = std::to_string(i + 1);
    row += '\t';
    detail::appendFixed(row, table.time_s[i], 6);
    for (const auto& series : table.positions_m) {
      const algo::Vec3& p = series[i];
      const bool missing = algo::isMissing(p);  // all three fields empty
      for (double v : {p.x, p.y, p.z}) {
        row += '\t';
        if (!missing) detail::appendFixed(row, v * kMillimetresPerMetre, 4);
      }
    }
    row += '\n';
    out << row;
  }
}

MarkerTable readViconCsv(const std::string& path) {
  std::ifstream in = detail::openForReading(path);
  return readViconCsv(in, path);
}

MarkerTable readViconCsv(std::istream& in, const std::string& sourceName) {
  LineReader reader(in, sourceName);
  std::string line;
  bool found = false;
  while (reader.next(line)) {
    const auto fields = detail::splitFields(line, ',');
    if (!fields.empty() && fields[0] == "Trajectories") {
      found = true;
      break;
    }
  }
  if (!found) reader.fail("no 'Trajectories' section: not a Vicon Nexus CSV export");
  MarkerTable table;
  if (!reader.next(line)) reader.fail("truncated Vicon CSV: no rate line after 'Trajectories'");
  table.dataRate_Hz = detail::parseNumber(detail::splitFields(line, ',')[0], reader, "rate");
  if (!(table.dataRate_Hz > 0.0)) reader.fail("rate must be > 0");
  if (!reader.next(line)) reader.fail("truncated Vicon CSV: no marker names row");
  table.names = markerNames(detail::splitFields(line, ','), reader);
  if (table.names.empty()) reader.fail("no marker names in the names row");
  if (!reader.next(line)) reader.fail("truncated Vicon CSV: no Frame/Sub Frame/X/Y/Z row");
  const auto axisFields = detail::splitFields(line, ',');
  if (axisFields.empty() || axisFields[0] != "Frame") {
    reader.fail("expected the 'Frame,Sub Frame,X,Y,Z,...' row");
  }
  if (!reader.next(line)) reader.fail("truncated Vicon CSV: no units row");
  const auto unitFields = detail::splitFields(line, ',');
  std::vector<double> metresPerUnit;
  for (std::size_t m = 0; m < table.names.size(); ++m) {
    const std::size_t f = 2 + 3 * m;
    if (f >= unitFields.size()) reader.fail("units row is shorter than the names row");
    metresPerUnit.push_back(metresPer(std::string(unitFields[f]), reader));
  }
  table.positions_m.resize(table.names.size());
  while (reader.next(line)) {
    const auto fields = detail::splitFields(line, ',');
    if (detail::allEmpty(fields)) break;  // end of the Trajectories block
    const double frame = readMarkerRow(fields, reader, 0, table, metresPerUnit);
    table.time_s.push_back((frame - 1.0) / table.dataRate_Hz);
  }
  table.headerFrameCount = table.time_s.size();
  return table;
}

}  // namespace armcap::daemon
