// Line-oriented text parsing shared by the format readers (private to daemon_formats).
#pragma once

#include <armcap/daemon/formats.h>

#include <fstream>
#include <istream>
#include <string>
#include <string_view>
#include <vector>

namespace armcap::daemon::detail {

/// Reads lines (CRLF or LF), counting them for error messages.
class LineReader {
 public:
  LineReader(std::istream& in, std::string source) : in_(in), source_(std::move(source)) {}

  /// Next line without its end-of-line; false at the end of the input.
  bool next(std::string& line);
  std::size_t lineNumber() const { return lineNumber_; }
  const std::string& source() const { return source_; }

  /// Throws FormatError for the current line.
  [[noreturn]] void fail(const std::string& problem) const;

 private:
  std::istream& in_;
  std::string source_;
  std::size_t lineNumber_ = 0;
};

/// The field separator of a line: tab if it holds one, else comma if it holds one, else
/// ' ' (runs of spaces separate fields).
char detectDelimiter(std::string_view line);

/// Splits a line on delimiter; fields keep empty strings (an empty field is a missing
/// value). With ' ', runs of blanks count as one separator and edges are trimmed.
std::vector<std::string_view> splitFields(std::string_view line, char delimiter);

/// Leading and trailing blanks removed.
std::string_view trim(std::string_view text);

/// True when every field is empty after trimming (e.g. ",,,,").
bool allEmpty(const std::vector<std::string_view>& fields);

/// The field as a finite number; empty -> NaN. Anything else fails with the line and
/// `what` ("column 'Time'") named.
double parseOptionalNumber(std::string_view field, const LineReader& reader,
                           const std::string& what);
/// As parseOptionalNumber, but an empty field fails too.
double parseNumber(std::string_view field, const LineReader& reader, const std::string& what);

/// A count (frames, markers, rows): an integer 0..1e9, else fails naming `what`.
std::size_t parseCount(std::string_view field, const LineReader& reader, const std::string& what);

/// Appends value with `decimals` fixed decimals; NaN appends nothing (an empty field).
void appendFixed(std::string& out, double value, int decimals);

/// Opens a file for reading/writing or throws FormatError naming it.
std::ifstream openForReading(const std::string& path);
std::ofstream openForWriting(const std::string& path);
/// Throws FormatError if the stream failed while writing.
void checkWritten(std::ostream& out, const std::string& path);

}  // namespace armcap::daemon::detail
