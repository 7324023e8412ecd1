// File formats of daemon/armcap/cli.md: OpenSim TRC, Vicon Nexus CSV, angles.csv, OpenSim .mot,
// and the measure catalogue of metrics.json.
//
// Conventions shared by every reader and writer here:
// - Positions are metres in memory, whatever the file's unit (one conversion: unitToMetres).
// - Angles are degrees in memory and in files, algo/kinematics.md's order θ1..θ4.
// - A missing value is NaN in memory and an empty field in a file.
// - Header counts (TRC NumFrames, .mot nRows) are informative: readers return the rows the
//   file really holds and keep the header's claim beside them (real files disagree: the
//   pyomeca TRC says 652 frames and holds 93).
// - Any malformed input throws FormatError "<file>:<line>: <what is wrong>".
#pragma once

#include <armcap/algo/types.h>

#include <array>
#include <cstddef>
#include <iosfwd>
#include <stdexcept>
#include <string>
#include <vector>

namespace armcap::daemon {

/// A file that cannot be read or written as its format says. what() is one line:
/// "<source>:<line>: <problem>" (line 0: "<source>: <problem>").
class FormatError : public std::runtime_error {
 public:
  FormatError(const std::string& source, std::size_t line, const std::string& problem);
  const std::string& source() const { return source_; }
  std::size_t line() const { return line_; }  ///< 1-based; 0 when not about one line

 private:
  std::string source_;
  std::size_t line_;
};

/// Metres per file unit: "mm" 0.001, "cm" 0.01, "m" 1. Throws std::invalid_argument otherwise.
double unitToMetres(const std::string& unit);

// ---------------------------------------------------------------------------------------
// Marker trajectories (TRC, Vicon CSV)
// ---------------------------------------------------------------------------------------

/// Marker trajectories sampled at common times.
struct MarkerTable {
  double dataRate_Hz = 0.0;  ///< nominal rate from the header, Hz
  std::vector<std::string> names;
  std::vector<double> time_s;                        ///< one per frame
  std::vector<std::vector<algo::Vec3>> positions_m;  ///< [marker][frame], NaN = missing
  std::size_t headerFrameCount = 0;  ///< frames the header claimed (reading); 0 if none

  std::size_t frameCount() const { return time_s.size(); }
  /// Index of a marker by exact name, or by the part after "Subject:" (Vicon prefixes names
  /// with the subject); npos when absent.
  std::size_t indexOf(const std::string& name) const;
  static constexpr std::size_t npos = static_cast<std::size_t>(-1);
};

/// Reads an OpenSim TRC file (PathFileType 4; tab- or comma-separated, mm/cm/m).
/// A marker with any empty coordinate in a row is missing in that frame. Marker m's name is
/// in column 3m+3 of the names row (as in its data rows): an empty name slot before a named
/// marker, or a name in another column, is a FormatError naming the column (both readers).
MarkerTable readTrc(const std::string& path);
MarkerTable readTrc(std::istream& in, const std::string& sourceName);

/// Writes a TRC file (tab-separated, mm, 4 decimals; missing samples as empty fields).
/// Throws std::invalid_argument on inconsistent sizes or a marker name that is empty or holds
/// a tab or line break, FormatError when the file cannot be written.
void writeTrc(const std::string& path, const MarkerTable& table);
void writeTrc(std::ostream& out, const MarkerTable& table, const std::string& fileName);

/// Reads the "Trajectories" block of a Vicon Nexus CSV export: the rate line, the names row,
/// the X/Y/Z row, the units row, then one row per frame (empty cells = missing) until a
/// blank line or the end. time_s = (frame - 1) / rate, as in the C3D.
MarkerTable readViconCsv(const std::string& path);
MarkerTable readViconCsv(std::istream& in, const std::string& sourceName);

// ---------------------------------------------------------------------------------------
// Joint angles (angles.csv, OpenSim .mot)
// ---------------------------------------------------------------------------------------

/// The header line of angles.csv (daemon/armcap/cli.md), exactly.
inline constexpr const char* kAnglesCsvHeader =
    "time_s,shoulder_flexion_deg,shoulder_abduction_deg,shoulder_rotation_deg,"
    "elbow_flexion_deg";

/// Joint-angle time series in degrees: angles_deg[i] = θ1..θ4 at time_s[i]; NaN where a
/// joint could not be estimated.
struct AngleTable {
  std::vector<double> time_s;
  std::vector<std::array<double, 4>> angles_deg;
};

/// angles.csv: the exact header, time with 6 decimals, angles with 4, empty = missing.
void writeAnglesCsv(const std::string& path, const AngleTable& table);
void writeAnglesCsv(std::ostream& out, const AngleTable& table);
AngleTable readAnglesCsv(const std::string& path);
AngleTable readAnglesCsv(std::istream& in, const std::string& sourceName);

/// angles_trust.csv, beside angles.csv and row for row with it: the same header and time
/// column, one word per joint saying how far its angle is a measurement (AngleTrust of
/// trajectory_pipeline.h: measured, constrained, bridged, not_observable, not_estimated).
struct AngleTrustTable {
  std::vector<double> time_s;
  std::vector<std::array<const char*, 4>> words;
};
void writeAngleTrustCsv(const std::string& path, const AngleTrustTable& table);

/// angles_trust.csv read back, for scoring the measured samples apart from the rest: per row
/// and joint, whether its word is `measured`. Throws FormatError on a wrong header, a bad
/// time or a field that is not a lowercase word.
struct AngleMeasuredTable {
  std::vector<double> time_s;
  std::vector<std::array<bool, 4>> measured;
};
AngleMeasuredTable readAngleTrustCsv(const std::string& path);

/// A generic OpenSim .mot/.sto table (tab, comma or space separated).
struct MotTable {
  std::string name;                       ///< first header line
  bool inDegrees = true;                  ///< header inDegrees=yes|no (yes when absent)
  std::size_t headerRowCount = 0;         ///< header nRows (informative)
  std::vector<std::string> columns;       ///< column labels, "time" first
  std::vector<std::vector<double>> data;  ///< [column][row]

  std::size_t rowCount() const { return data.empty() ? 0 : data.front().size(); }
  /// Index of a column by exact label; npos when absent.
  std::size_t indexOf(const std::string& column) const;
  /// A column's values by label; throws std::out_of_range naming the column when absent.
  const std::vector<double>& column(const std::string& label) const;
  static constexpr std::size_t npos = static_cast<std::size_t>(-1);
};

MotTable readMot(const std::string& path);
MotTable readMot(std::istream& in, const std::string& sourceName);

/// Writes angles as an OpenSim motion file with algo/kinematics.md's mapping: arm_flex = θ1,
/// arm_add = −θ2, arm_rot = θ3, elbow_flex = θ4, suffix _r or _l by side. OpenSim has no
/// "missing": rows with any NaN angle are left out (interpolating would invent motion), and
/// nRows counts the rows written.
void writeAnglesMot(const std::string& path, const AngleTable& table, algo::Side side);
void writeAnglesMot(std::ostream& out, const AngleTable& table, algo::Side side,
                    const std::string& name);

/// Maps a .mot's arm_flex/arm_add/arm_rot/elbow_flex columns (_r, else _l) back to θ1..θ4
/// with the signs above, converting radians when inDegrees=no. Throws FormatError naming
/// the source and the missing column.
AngleTable anglesFromMot(const MotTable& mot, const std::string& sourceName);

/// Reads angles from a file by its extension: ".mot"/".sto" via readMot + anglesFromMot,
/// anything else as angles.csv.
AngleTable readAngleFile(const std::string& path);

// ---------------------------------------------------------------------------------------
// metrics.json's measure catalogue
// ---------------------------------------------------------------------------------------

/// Every outcome measure (algo::measureInfo) as the JSON object text that metrics.json's
/// "units" and the API's "measures" carry: {"NAME": {"unit", "description", "noise_floor"}}.
std::string measureCatalogueJson();

}  // namespace armcap::daemon
