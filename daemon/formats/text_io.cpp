// Line-oriented text parsing shared by the format readers, and the FormatError type.
#include "text_io.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace armcap::daemon {

namespace {
std::string formatMessage(const std::string& source, std::size_t line, const std::string& problem) {
  if (line == 0) return source + ": " + problem;
  return source + ":" + std::to_string(line) + ": " + problem;
}
}  // namespace

FormatError::FormatError(const std::string& source, std::size_t line, const std::string& problem)
    : std::runtime_error(formatMessage(source, line, problem)), source_(source), line_(line) {}

double unitToMetres(const std::string& unit) {
  // The one place where file units become metres (TRC header, Vicon units row).
  if (unit == "mm") return 0.001;
  if (unit == "cm") return 0.01;
  if (unit == "m") return 1.0;
  throw std::invalid_argument("unknown length unit '" + unit + "' (expected mm, cm or m)");
}

}  // namespace armcap::daemon

namespace armcap::daemon::detail {

bool LineReader::next(std::string& line) {
  if (!std::getline(in_, line)) return false;
  ++lineNumber_;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return true;
}

void LineReader::fail(const std::string& problem) const {
  throw FormatError(source_, lineNumber_, problem);
}

char detectDelimiter(std::string_view line) {
  if (line.find('\t') != std::string_view::npos) return '\t';
  if (line.find(',') != std::string_view::npos) return ',';
  return ' ';
}

std::string_view trim(std::string_view text) {
  const std::size_t first = text.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  const std::size_t last = text.find_last_not_of(" \t");
  return text.substr(first, last - first + 1);
}

std::vector<std::string_view> splitFields(std::string_view line, char delimiter) {
  std::vector<std::string_view> fields;
  if (delimiter == ' ') {
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      if (i >= line.size()) break;
      const std::size_t start = i;
      while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
      fields.push_back(line.substr(start, i - start));
    }
    return fields;
  }
  std::size_t start = 0;
  while (true) {
    const std::size_t end = line.find(delimiter, start);
    if (end == std::string_view::npos) {
      fields.push_back(trim(line.substr(start)));
      break;
    }
    fields.push_back(trim(line.substr(start, end - start)));
    start = end + 1;
  }
  return fields;
}

bool allEmpty(const std::vector<std::string_view>& fields) {
  for (std::string_view f : fields) {
    if (!trim(f).empty()) return false;
  }
  return true;
}

double parseOptionalNumber(std::string_view field, const LineReader& reader,
                           const std::string& what) {
  field = trim(field);
  if (field.empty()) return algo::kNaN;
  std::string_view digits = field;
  if (digits.front() == '+') digits.remove_prefix(1);  // from_chars refuses a leading '+'
  double value = 0.0;
  const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  if (error != std::errc() || end != digits.data() + digits.size()) {
    reader.fail(what + ": '" + std::string(field) + "' is not a number");
  }
  if (std::isnan(value)) return algo::kNaN;  // "NaN" written by some tools: missing
  if (!std::isfinite(value)) reader.fail(what + ": '" + std::string(field) + "' is not finite");
  return value;
}

double parseNumber(std::string_view field, const LineReader& reader, const std::string& what) {
  const double value = parseOptionalNumber(field, reader, what);
  if (std::isnan(value)) reader.fail(what + ": empty or NaN where a number is required");
  return value;
}

std::size_t parseCount(std::string_view field, const LineReader& reader, const std::string& what) {
  constexpr double kLargestCount = 1e9;  // far beyond any real file; keeps the cast defined
  const double value = parseNumber(field, reader, what);
  if (value < 0.0 || value > kLargestCount || value != std::floor(value)) {
    reader.fail(what + ": '" + std::string(trim(field)) + "' is not a count (0, 1, 2, ...)");
  }
  return static_cast<std::size_t>(value);
}

void appendFixed(std::string& out, double value, int decimals) {
  if (std::isnan(value)) return;
  char small[64];
  const int n = std::snprintf(small, sizeof small, "%.*f", decimals, value);
  if (n <= 0) return;
  // %f writes every integer digit: from |value| ~ 1e58 the text outgrows the buffer, and n
  // (the length it needed) must not be read from it (fuzz_angles_csv: stack overflow).
  std::string large;
  const char* buffer = small;
  if (n >= static_cast<int>(sizeof small)) {
    large.resize(static_cast<std::size_t>(n) + 1);
    std::snprintf(large.data(), large.size(), "%.*f", decimals, value);
    buffer = large.data();
  }
  // "-0.0000" reads as a sign where there is none: write such values as "0.0000".
  const bool negativeZero =
      buffer[0] == '-' && std::strspn(buffer + 1, "0.") == static_cast<std::size_t>(n - 1);
  out.append(buffer + (negativeZero ? 1 : 0), static_cast<std::size_t>(n - (negativeZero ? 1 : 0)));
}

std::ifstream openForReading(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FormatError(path, 0, std::string("cannot open: ") + std::strerror(errno));
  return in;
}

std::ofstream openForWriting(const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw FormatError(path, 0, std::string("cannot create: ") + std::strerror(errno));
  return out;
}

void checkWritten(std::ostream& out, const std::string& path) {
  out.flush();
  if (!out) throw FormatError(path, 0, "write failed (disk full?)");
}

}  // namespace armcap::daemon::detail
