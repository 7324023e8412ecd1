// Journald-style logging to stderr: "<priority>message", one write() per line.
#include <armcap/daemon/log.h>

#include <unistd.h>

#include <atomic>
#include <cstdarg>
#include <cstdio>

namespace armcap::daemon {

namespace {
std::atomic<int> gLevel{static_cast<int>(LogLevel::Info)};

void logFormatted(LogLevel level, const char* format, va_list args) {
  if (static_cast<int>(level) > gLevel.load()) return;
  char text[2048];
  std::vsnprintf(text, sizeof text, format, args);
  logLine(level, text);
}
}  // namespace

LogLevel parseLogLevel(const std::string& text) {
  if (text == "error") return LogLevel::Error;
  if (text == "warning") return LogLevel::Warning;
  if (text == "debug") return LogLevel::Debug;
  return LogLevel::Info;
}

void setLogLevel(LogLevel level) { gLevel.store(static_cast<int>(level)); }

void logLine(LogLevel level, const std::string& message) {
  if (static_cast<int>(level) > gLevel.load()) return;
  // One buffer, one write(): stderr is shared by the loop, capture and job threads.
  std::string line = "<" + std::to_string(static_cast<int>(level)) + ">";
  for (char c : message) line += (c == '\n') ? ' ' : c;
  line += '\n';
  const char* data = line.data();
  size_t left = line.size();
  while (left > 0) {
    const ssize_t n = ::write(STDERR_FILENO, data, left);
    if (n <= 0) return;  // nowhere to complain to
    data += n;
    left -= static_cast<size_t>(n);
  }
}

#define ARMCAP_LOG_WRAPPER(name, level) \
  void name(const char* format, ...) {  \
    va_list args;                       \
    va_start(args, format);             \
    logFormatted(level, format, args);  \
    va_end(args);                       \
  }
ARMCAP_LOG_WRAPPER(logError, LogLevel::Error)
ARMCAP_LOG_WRAPPER(logWarning, LogLevel::Warning)
ARMCAP_LOG_WRAPPER(logInfo, LogLevel::Info)
ARMCAP_LOG_WRAPPER(logDebug, LogLevel::Debug)
#undef ARMCAP_LOG_WRAPPER

}  // namespace armcap::daemon
