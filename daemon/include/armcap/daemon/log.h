// armcapd's logging: one line per message on stderr with a journald priority prefix.
#pragma once

#include <string>

namespace armcap::daemon {

/// syslog priorities journald understands as "<N>" line prefixes.
enum class LogLevel { Error = 3, Warning = 4, Info = 6, Debug = 7 };

/// "error" | "warning" | "info" | "debug" (config [log] level); unknown text gives Info.
LogLevel parseLogLevel(const std::string& text);

/// Messages less important than level are dropped. Thread-safe; default Info.
void setLogLevel(LogLevel level);

/// Writes "<N>message\n" to stderr in one write(), so lines from threads never interleave.
/// Thread-safe; never throws.
void logLine(LogLevel level, const std::string& message);

/// printf-style convenience wrappers over logLine.
void logError(const char* format, ...) __attribute__((format(printf, 1, 2)));
void logWarning(const char* format, ...) __attribute__((format(printf, 1, 2)));
void logInfo(const char* format, ...) __attribute__((format(printf, 1, 2)));
void logDebug(const char* format, ...) __attribute__((format(printf, 1, 2)));

}  // namespace armcap::daemon
