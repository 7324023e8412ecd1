// armcap-hub: pulls every configured kiosk into PostgreSQL on a schedule and on demand
// (daemon/hub/hub.md).
#include <armcap/daemon/hub/fhir_export.h>
#include <armcap/daemon/hub/hub_config.h>
#include <armcap/daemon/hub/hub_database.h>
#include <armcap/daemon/hub/hub_puller.h>
#include <armcap/daemon/log.h>
#include <armcap/daemon/notify.h>
#include <armcap/daemon/version.h>

#include "hub_dashboard_server.h"
#include "hub_http.h"
#include "hub_metrics_server.h"
#include "hub_passwords.h"

#include <CLI/CLI.hpp>

#include <signal.h>
#include <time.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <string>

namespace {

using namespace armcap::daemon;
using Clock = std::chrono::steady_clock;

constexpr const char* kDefaultConfig = "/etc/armcap/armcap-hub.toml";

int fail(const std::string& message) {
  std::fprintf(stderr, "armcap-hub: %s\n", message.c_str());
  return 1;
}

// A command line that cannot be run: exit 2.
int usageError(const std::string& message) {
  std::fprintf(stderr, "armcap-hub: %s (see --help)\n", message.c_str());
  return 2;
}

double nowUnix_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// The signals armcap-hub acts on, blocked in every thread and taken by sigtimedwait(): TERM
// and INT stop it (between two sessions), USR1 pulls every kiosk now (on demand).
sigset_t handledSignals() {
  sigset_t set;
  sigemptyset(&set);
  for (int s : {SIGTERM, SIGINT, SIGUSR1}) sigaddset(&set, s);
  return set;
}

bool stopPending() {
  sigset_t pending;
  sigpending(&pending);
  return sigismember(&pending, SIGTERM) == 1 || sigismember(&pending, SIGINT) == 1;
}

std::string describe(const HubKiosk& kiosk, const PullOutcome& o) {
  char text[256];
  std::snprintf(text, sizeof text, "kiosk %s: %s, %d sessions stored, cursor %lld -> %lld",
                kiosk.name.c_str(),
                o.skipped ? "skipped" : o.stopped ? "stopped" : o.ok ? "ok" : "failed",
                o.sessionsStored, static_cast<long long>(o.cursorBefore),
                static_cast<long long>(o.cursorAfter));
  std::string line = text;
  if (!o.error.empty()) line += ": " + o.error;
  return line;
}

// --once: every kiosk (or the one named) now, whatever its backoff; 0 when all succeeded.
int pullOnce(const HubConfig& config, const std::string& only) {
  HubDatabase database(config.database);
  database.closeInterruptedPulls();
  bool allOk = true;
  bool found = only.empty();
  for (const HubKiosk& kiosk : config.kiosks) {
    if (!only.empty() && kiosk.name != only) continue;
    found = true;
    database.registerKiosk(kiosk);
    const PullOutcome o = pullKiosk(database, config, kiosk, "demand", stopPending);
    std::printf("%s\n", describe(kiosk, o).c_str());
    allOk = allOk && o.ok;
  }
  if (!found) return fail("--kiosk " + only + ": no such kiosk in the configuration");
  return allOk ? 0 : 1;
}

// The daemon: each kiosk every pull_interval_s unless its backoff says later; SIGUSR1 pulls
// all now. A lost database is reconnected after backoff_initial_s.
int run(const HubConfig& config) {
  Notifier notifier;
  std::unique_ptr<HubMetricsServer> metrics;
  if (!config.metricsListen.empty()) {
    metrics = std::make_unique<HubMetricsServer>(config.metricsListen, config.database);
    const std::string host = config.metricsListen.substr(0, config.metricsListen.rfind(':'));
    logInfo("hub: metrics on http://%s:%d/metrics", host.c_str(), metrics->port());
  }
  std::unique_ptr<HubDashboardServer> dashboard;
  if (!config.dashboardListen.empty()) {
    dashboard = std::make_unique<HubDashboardServer>(config);
    const std::string host = config.dashboardListen.substr(0, config.dashboardListen.rfind(':'));
    logInfo("hub: dashboard on %s://%s:%d/", dashboard->https() ? "https" : "http", host.c_str(),
            dashboard->port());
  }
  std::unique_ptr<HubDatabase> database;
  std::map<std::string, Clock::time_point> nextDue;  // by the schedule, not the backoff
  bool demand = false;
  bool ready = false;
  for (;;) {
    double wait_s = config.pullInterval_s;
    try {
      if (!database) {
        database = std::make_unique<HubDatabase>(config.database);
        const int closed = database->closeInterruptedPulls();
        if (closed > 0) logInfo("hub: %d pulls were interrupted by the end of a hub process", closed);
        for (const HubKiosk& kiosk : config.kiosks) database->registerKiosk(kiosk);
        logInfo("hub: database schema version %d, %zu kiosks", database->schemaVersion(),
                config.kiosks.size());
        if (!ready) notifier.ready("pulling " + std::to_string(config.kiosks.size()) + " kiosks");
        ready = true;
      }
      const bool onDemand = demand;
      demand = false;
      for (const HubKiosk& kiosk : config.kiosks) {
        if (stopPending()) break;
        const auto now = Clock::now();
        const HubKioskState state = database->kioskState(kiosk.name);
        const double backoffLeft_s = state.nextAttemptUnix_s - nowUnix_s();
        const auto due = nextDue.count(kiosk.name) ? nextDue[kiosk.name] : now;
        const double scheduleLeft_s = std::chrono::duration<double>(due - now).count();
        if (!onDemand && (scheduleLeft_s > 0 || backoffLeft_s > 0)) {
          wait_s = std::min(wait_s, std::max(scheduleLeft_s, backoffLeft_s));
          continue;
        }
        nextDue[kiosk.name] = now + std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double>(config.pullInterval_s));
        const PullOutcome o =
            pullKiosk(*database, config, kiosk, onDemand ? "demand" : "schedule", stopPending);
        if (o.ok) {
          logLine(o.sessionsStored > 0 ? LogLevel::Info : LogLevel::Debug,
                  "hub: " + describe(kiosk, o));
        } else if (!o.stopped && !o.skipped) {
          wait_s = std::min(wait_s, backoffDelay_s(config, state.failures + 1));
        }
      }
    } catch (const HubDatabaseError& e) {
      logError("%s (retrying in %.1f s)", e.what(), config.backoffInitial_s);
      database.reset();
      wait_s = config.backoffInitial_s;
    }
    const sigset_t signals = handledSignals();
    const double seconds = std::max(0.05, wait_s);
    timespec timeout{static_cast<time_t>(seconds),
                     static_cast<long>((seconds - static_cast<double>(static_cast<time_t>(seconds))) * 1e9)};
    const int signal = sigtimedwait(&signals, nullptr, &timeout);
    if (signal == SIGTERM || signal == SIGINT) {
      notifier.stopping("stopping");
      logInfo("hub: stopping (signal %d)", signal);
      return 0;
    }
    if (signal == SIGUSR1) {
      logInfo("hub: pull on demand (SIGUSR1)");
      demand = true;
    }
  }
}

// --fhir: one stored session's measures as a FHIR R4 Bundle, to a file (written whole, then
// renamed into place) or to stdout.
int exportFhir(const HubConfig& config, const std::string& uid, const std::string& outPath) {
  HubDatabase database(config.database);
  const std::optional<HubSessionExport> session = database.sessionExport(uid);
  if (!session) return fail("--fhir " + uid + ": the hub holds no such session");
  if (session->state != "done")
    return fail("--fhir " + uid + ": the session is " + session->state +
                ", not processed yet: it has no measures to export");
  const std::string bundle = fhirBundleJson(*session, isoUtc(nowUnix_s()));
  if (outPath.empty()) {
    std::fputs(bundle.c_str(), stdout);
    return 0;
  }
  const std::string part = outPath + ".part";
  {
    std::ofstream out(part, std::ios::binary | std::ios::trunc);
    out << bundle;
    out.close();
    if (!out) return fail("--out " + outPath + ": cannot write " + part);
  }
  std::error_code error;
  std::filesystem::rename(part, outPath, error);
  if (error) return fail("--out " + outPath + ": " + error.message());
  return 0;
}

// --add-user: the clinic user NAME with the password read from stdin (its first line), added
// or given the new password.
int addUser(const HubConfig& config, const std::string& name) {
  if (!isClinicUserName(name))
    return usageError("--add-user " + name + ": expected 1-64 letters, digits, '.', '-', '_' or '@'");
  std::string password;
  if (!std::getline(std::cin, password) && password.empty())
    return fail("--add-user " + name + ": no password on stdin (one line)");
  if (!password.empty() && password.back() == '\r') password.pop_back();
  if (password.size() < 10)
    return fail("--add-user " + name + ": the password is shorter than 10 characters");
  HubDatabase database(config.database);
  const bool added = database.setClinicUser(name, hashPassword(password));
  std::printf("clinic user %s: %s\n", name.c_str(), added ? "added" : "password changed");
  return 0;
}

int removeUser(const HubConfig& config, const std::string& name) {
  HubDatabase database(config.database);
  if (!database.removeClinicUser(name)) return fail("--remove-user " + name + ": no such clinic user");
  std::printf("clinic user %s: removed, with its logins\n", name.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"armcap-hub: pulls armcap kiosks into PostgreSQL (daemon/hub/hub.md)", "armcap-hub"};
  std::string configPath = kDefaultConfig;
  bool once = false;
  bool check = false;
  bool version = false;
  std::string kiosk;
  app.add_option("--config", configPath, std::string("configuration file (default ") + kDefaultConfig + ")");
  app.add_flag("--once", once, "pull every kiosk now (whatever its backoff), print one line each, exit");
  app.add_option("--kiosk", kiosk, "with --once: only this kiosk");
  std::string fhirUid;
  std::string outPath;
  app.add_option("--fhir", fhirUid, "print session UID's measures as a FHIR R4 Bundle (JSON), exit");
  app.add_option("--out", outPath, "with --fhir: write the Bundle to this file instead");
  std::string addUserName;
  std::string removeUserName;
  app.add_option("--add-user", addUserName,
                 "add clinic user NAME (or set its password), the password read from stdin, exit");
  app.add_option("--remove-user", removeUserName, "remove clinic user NAME and its logins, exit");
  app.add_flag("--check-config", check, "validate the configuration and exit");
  app.add_flag("--version", version, "print the version, exit");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app.help().c_str(), stdout);
    return 0;
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "armcap-hub: %s (see --help)\n", e.what());
    return 2;
  }
  if (version) {
    std::printf("armcap-hub %s\n", armcap::kVersion);
    return 0;
  }
  if (!kiosk.empty() && !once) return usageError("--kiosk needs --once");
  if (!outPath.empty() && fhirUid.empty()) return usageError("--out needs --fhir");
  if (!fhirUid.empty() && (once || check))
    return usageError("--fhir goes alone, without --once or --check-config");
  if (!fhirUid.empty() && !isSessionUid(fhirUid))
    return usageError("--fhir " + fhirUid + ": not a session uid (8-4-4-4-12 hex digits)");
  const int commands = !fhirUid.empty() + !addUserName.empty() + !removeUserName.empty() + once + check;
  if (commands > 1)
    return usageError("--once, --check-config, --fhir, --add-user and --remove-user go alone");
  const sigset_t signals = handledSignals();
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  try {
    const HubConfig config = loadHubConfig(configPath);
    setLogLevel(parseLogLevel(config.logLevel));
    if (check) {
      std::printf("%s: valid; %zu kiosks\n", configPath.c_str(), config.kiosks.size());
      return 0;
    }
    if (!fhirUid.empty()) return exportFhir(config, fhirUid, outPath);
    if (!addUserName.empty()) return addUser(config, addUserName);
    if (!removeUserName.empty()) return removeUser(config, removeUserName);
    return once ? pullOnce(config, kiosk) : run(config);
  } catch (const ConfigError& e) {
    return fail(e.what());
  } catch (const std::exception& e) {
    return fail(e.what());
  }
}
