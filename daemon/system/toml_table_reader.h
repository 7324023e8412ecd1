// Internal to armcap's configuration readers (armcapd.toml's key table, settings.cpp, and
// armcap-hub.toml): reading the file and its TOML, values as messages show them, and
// TableReader, one table read key by key with one-line errors that name the file, the table
// and the key, and every key left unread reported as unknown (armcap-hub.toml).
#pragma once

#include <armcap/daemon/config.h>

#include <toml++/toml.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

namespace armcap::daemon {

inline std::string quoted(const std::string& s) { return "\"" + s + "\""; }

/// A configuration file's whole text; ConfigError when it cannot be read.
inline std::string readConfigFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot read the configuration file");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

/// TOML text parsed; ConfigError "FILE:LINE: what" when it is not TOML.
inline toml::table parseToml(const std::string& text, const std::string& fileName) {
  try {
    return toml::parse(text, fileName);
  } catch (const toml::parse_error& e) {
    throw ConfigError(fileName + ":" + std::to_string(e.source().begin.line) + ": " +
                      std::string(e.description()));
  }
}

/// A TOML value as an error message shows it: "abc" quoted, 2.5, true, "a table", ...
inline std::string describeTomlValue(const toml::node& node) {
  if (node.is_table()) return "a table";
  if (node.is_array()) return "an array";
  if (node.is_string()) return quoted(*node.value<std::string>());
  if (node.is_boolean()) return *node.value<bool>() ? "true" : "false";
  if (node.is_integer()) return std::to_string(*node.value<long long>());
  if (node.is_floating_point()) {
    char text[64];
    std::snprintf(text, sizeof text, "%g", *node.value<double>());
    return text;
  }
  return "a date or time";
}

// Reads one table, remembering which keys it consumed so that leftovers are reported.
class TableReader {
 public:
  TableReader(const toml::table* table, std::string file, std::string name)
      : table_(table), file_(std::move(file)), name_(std::move(name)) {}

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw ConfigError(file_ + ": [" + name_ + "] " + key + ": " + what);
  }

  void string(const char* key, std::string& out,
              const std::vector<std::string_view>& allowed = {}) {
    const toml::node* node = find(key);
    if (!node) return;
    const auto value = node->value<std::string>();
    if (!node->is_string() || !value) fail(key, "expected a string, got " + describeTomlValue(*node));
    if (allowed.size() > 0) {
      std::string choices;
      bool ok = false;
      for (const std::string_view a : allowed) {
        choices += (choices.empty() ? "" : " | ") + quoted(std::string(a));
        ok = ok || *value == a;
      }
      if (!ok) fail(key, "expected " + choices + ", got " + quoted(*value));
    }
    out = *value;
  }

  void number(const char* key, double& out, double min, double max) {
    const toml::node* node = find(key);
    if (!node) return;
    if (!node->is_number()) fail(key, "expected a number, got " + describeTomlValue(*node));
    const double value = *node->value<double>();
    if (!std::isfinite(value) || value < min || value > max) fail(key, rangeText(min, max, value));
    out = value;
  }

  void integer(const char* key, int& out, long long min, long long max) {
    long long wide = out;
    integer(key, wide, min, max);
    out = static_cast<int>(wide);
  }

  void integer(const char* key, long long& out, long long min, long long max) {
    const toml::node* node = find(key);
    if (!node) return;
    if (!node->is_integer()) fail(key, "expected an integer, got " + describeTomlValue(*node));
    const long long value = *node->value<long long>();
    if (value < min || value > max) fail(key, rangeText(min, max, static_cast<double>(value)));
    out = value;
  }

  void boolean(const char* key, bool& out) {
    const toml::node* node = find(key);
    if (!node) return;
    if (!node->is_boolean()) fail(key, "expected true or false, got " + describeTomlValue(*node));
    out = *node->value<bool>();
  }

  // After every known key was read: anything left is a typo or a key from another version.
  void rejectUnknown() const {
    if (!table_) return;
    for (const auto& [key, node] : *table_) {
      const std::string k(key.str());
      if (!seen_.count(k)) fail(k, "unknown key");
    }
  }

 private:
  const toml::node* find(const char* key) {
    seen_.insert(key);
    return table_ ? table_->get(key) : nullptr;
  }

  static std::string rangeText(double min, double max, double value) {
    char text[160];
    std::snprintf(text, sizeof text, "expected a value in [%g, %g], got %g", min, max, value);
    return text;
  }

  const toml::table* table_;
  std::string file_;
  std::string name_;
  std::set<std::string> seen_;
};

}  // namespace armcap::daemon
