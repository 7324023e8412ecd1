// armcapd's configuration values that are more than a number: the jobs' daily window, the
// database and recordings paths. The file itself is read by settings.cpp's key table.
#include <armcap/daemon/config.h>

#include <string>

namespace armcap::daemon {

bool ScheduleWindow::contains(int minuteOfDay) const {
  if (immediate) return true;
  if (start_min == end_min) return false;
  if (start_min < end_min) return minuteOfDay >= start_min && minuteOfDay < end_min;
  return minuteOfDay >= start_min || minuteOfDay < end_min;  // wraps past midnight
}

namespace {

// "HH:MM" -> minutes after midnight, or -1.
int parseClock(const std::string& text) {
  if (text.size() != 5 || text[2] != ':') return -1;
  for (int i : {0, 1, 3, 4})
    if (text[i] < '0' || text[i] > '9') return -1;
  const int hours = (text[0] - '0') * 10 + (text[1] - '0');
  const int minutes = (text[3] - '0') * 10 + (text[4] - '0');
  if (hours > 24 || minutes > 59 || (hours == 24 && minutes != 0)) return -1;
  return hours * 60 + minutes;
}

}  // namespace

ScheduleWindow parseScheduleWindow(const std::string& text) {
  ScheduleWindow window;
  if (text == "immediate") {
    window.immediate = true;
    return window;
  }
  const int start = text.size() == 11 && text[5] == '-' ? parseClock(text.substr(0, 5)) : -1;
  const int end = start >= 0 ? parseClock(text.substr(6, 5)) : -1;
  if (start < 0 || end < 0 || start == end)
    throw ConfigError("expected \"HH:MM-HH:MM\" or \"immediate\", got \"" + text + "\"");
  window.start_min = start % 1440;
  window.end_min = end % 1440;
  return window;
}

std::string DaemonConfig::databasePath() const { return storage.stateDir + "/armcap.db"; }

std::string DaemonConfig::recordingsPath() const {
  return session.recordingDir.empty() ? storage.stateDir + "/recordings" : session.recordingDir;
}

}  // namespace armcap::daemon
