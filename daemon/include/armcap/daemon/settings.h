// The configuration file's one key table: every key of armcapd.toml (daemon/daemon.md),
// declared once with its type, unit, range, default, whether SIGHUP applies it and its
// meaning. That table parses the file for armcapd and for `armcap process/ik --config`,
// prints the effective settings (`armcapd --check-config`) and the key list
// (`armcapd --print-keys`), and applies the live keys on SIGHUP.
#pragma once

#include <armcap/daemon/config.h>
#include <armcap/daemon/process_pipeline.h>

#include <string>
#include <vector>

namespace armcap::daemon {

/// Everything one configuration file sets: armcapd's own tables, and the processing tables
/// ([pipeline], [subject]'s defaults, [markers], [tracker], [depth], [ik]) filled into the
/// structs the pipeline's libraries own.
struct Settings {
  DaemonConfig daemon;
  /// [subject]'s keys given in the file are also here, as the subject under a recording's
  /// subject.json (SubjectOverrides: absent keys stay unset).
  ProcessSettings processing;
};

/// One key of the table, described for people: `armcapd --print-keys` and the tests that
/// hold daemon/daemon.md and config/armcapd.toml to the table.
struct SettingKey {
  std::string table;         ///< "camera", "ik", ...
  std::string name;          ///< "tilt_deg"
  std::string type;          ///< "string", "choice", "number", "integer", "boolean", "[min, max]"
  std::string unit;          ///< "s", "deg", "m", ... ("" = none)
  std::string range;         ///< "[-27, 27]", "(0, 1]", "\"right\" | \"left\"", "" = any
  std::string defaultValue;  ///< as TOML, as --check-config prints it for an empty file
  bool live = false;         ///< SIGHUP applies it; else it needs a restart
  std::string meaning;       ///< one line
};

/// The table, in the order --check-config prints it.
std::vector<SettingKey> settingKeys();

/// The table as Markdown rows (`armcapd --print-keys`; daemon/daemon.md holds the same rows).
std::string formatSettingKeys();

/// Reads and checks a configuration file. Throws ConfigError, one line
/// `FILE:LINE: [table] key: what` (`FILE: [table] key: what` when the problem is a key the
/// file lacks), for an unreadable file, a TOML syntax error, an unknown table or key, or a
/// bad value.
Settings loadSettings(const std::string& path);

/// Same, from text; fileName is only used in messages.
Settings parseSettings(const std::string& text, const std::string& fileName);

/// The effective settings as TOML, every key of every table with defaults filled in
/// (`armcapd --check-config`); parseSettings of it gives the same settings.
std::string formatSettings(const Settings& settings);

/// SIGHUP: copies the keys the table calls live from fresh into running and returns those
/// that differ but need a restart ("[camera]" when every key of the table needs one, else
/// "session.recording_dir"; comma-separated), so that the daemon can log them.
std::string applyLiveSettings(Settings& running, const Settings& fresh);

/// `armcap process --config`, `armcap ik --config`: the file read as loadSettings reads it
/// (the same keys, bounds and messages), its processing tables into settings; keys absent
/// from the file keep what settings holds. Throws ProcessError with ConfigError's line.
void loadProcessConfig(const std::string& path, ProcessSettings& settings);

/// parseSettings / loadSettings, armcapd's tables only.
DaemonConfig parseConfig(const std::string& text, const std::string& fileName);
DaemonConfig loadConfig(const std::string& path);

}  // namespace armcap::daemon
