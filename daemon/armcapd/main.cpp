// armcapd: the appliance daemon (daemon/armcap/cli.md, daemon/daemon.md), and its offline helpers.
#include <armcap/daemon/api_backend.h>
#include <armcap/daemon/appliance.h>
#include <armcap/daemon/config.h>
#include <armcap/daemon/formats.h>
#include <armcap/daemon/settings.h>
#include <armcap/daemon/storage.h>
#include <armcap/daemon/tls_certificate.h>
#include <armcap/daemon/version.h>

#include "appliance_impl.h"

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

using namespace armcap::daemon;

constexpr const char* kDefaultConfig = "/etc/armcap/armcapd.toml";

int fail(const std::string& message) {
  std::fprintf(stderr, "armcapd: %s\n", message.c_str());
  return 1;
}

// --export: a session's stored results (and the simulator's truth) as the files of
// daemon/armcap/cli.md.
int exportSession(const DaemonConfig& config, long long sessionId, const std::string& outDir) {
  Storage storage(config.databasePath());
  const auto session = storage.session(sessionId);
  if (!session)
    return fail("no session " + std::to_string(sessionId) + " in " + config.databasePath());
  std::filesystem::create_directories(outDir);
  int written = 0;
  for (const char* name : {"angles.csv", "angles.mot", "markers.trc", "report.json"}) {
    const auto content = storage.resultFile(sessionId, name);
    if (!content) continue;
    std::ofstream out(outDir + "/" + name, std::ios::binary);
    out << *content;
    if (!out) return fail("cannot write " + outDir + "/" + name);
    std::printf("%s/%s\n", outDir.c_str(), name);
    ++written;
  }
  const auto truth = storage.truthAngles(sessionId);
  if (!truth.empty()) {
    AngleTable table;
    for (const AngleRow& row : truth) {
      table.time_s.push_back(row.time_s);
      table.angles_deg.push_back(row.anglesDeg);
    }
    writeAnglesCsv(outDir + "/truth.csv", table);
    std::printf("%s/truth.csv\n", outDir.c_str());
    ++written;
  }
  if (written == 0)
    return fail("session " + std::to_string(sessionId) + " is " + sessionStateName(session->state) +
                " and has no results yet");
  return 0;
}

int listSessions(const DaemonConfig& config) {
  Storage storage(config.databasePath());
  std::printf("%-6s %-12s %-21s %9s %8s %s\n", "id", "state", "started_at", "duration", "samples",
              "end");
  for (const SessionInfo& s : storage.sessions(0, 1000)) {
    std::printf("%-6lld %-12s %-21s %8.1fs %8lld %s%s%s\n", static_cast<long long>(s.id),
                sessionStateName(s.state), s.startedAt.c_str(), s.duration_s,
                static_cast<long long>(s.sampleCount), endReasonName(s.endReason),
                s.cutShort ? " (cut short)" : "", s.error.empty() ? "" : (" " + s.error).c_str());
  }
  return 0;
}

// --fingerprint: the SHA-256 of the certificate the API serves, as armcap-hub's `fingerprint`
// takes it. Reads only: the self-made certificate appears at armcapd's first start, as the
// user armcapd runs as, so that its key stays that user's.
int printFingerprint(const DaemonConfig& config) {
  std::string path;
  if (config.api.tls == "self-signed")
    path = selfSignedCertificatePath(config.storage.stateDir);
  else if (!config.api.tlsCert.empty())
    path = config.api.tlsCert;
  else
    return fail("the API serves plain HTTP: no certificate (set [api] tls = \"self-signed\", or "
                "tls_cert and tls_key)");
  std::ifstream in(path, std::ios::binary);
  if (!in)
    return fail(path + ": cannot read the certificate" +
                (config.api.tls == "self-signed" ? std::string(" (armcapd makes it at its first start)")
                                                 : std::string()));
  std::stringstream pem;
  pem << in.rdbuf();
  std::printf("%s\n", certificateFingerprint(pem.str(), path).c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"armcapd: the armcap appliance daemon (daemon/daemon.md)", "armcapd"};
  std::string configPath;
  std::string checkPath;
  std::string stateDir;
  long long exportId = 0;
  std::string outDir;
  bool list = false;
  bool fingerprint = false;
  bool printKeys = false;
  bool version = false;
  app.add_option("--config", configPath,
                 std::string("configuration file (default ") + kDefaultConfig + ")");
  app.add_option("--check-config", checkPath, "validate FILE, print the effective settings, exit");
  app.add_option("--state-dir", stateDir, "override [storage] state_dir");
  app.add_option("--export", exportId,
                 "write session ID's angles.csv, angles.mot, markers.trc, "
                 "report.json (and truth.csv for sim sessions), exit");
  app.add_option("--out", outDir, "output directory for --export");
  app.add_flag("--list", list, "list the stored sessions, exit");
  app.add_flag("--fingerprint", fingerprint,
               "print the SHA-256 fingerprint of the API's TLS certificate (armcap-hub's pin), exit");
  app.add_flag("--print-keys", printKeys,
               "print every configuration key (type, unit, range, default, SIGHUP) as a "
               "Markdown table, exit");
  app.add_flag("--version", version, "print the version, exit");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app.help().c_str(), stdout);
    return 0;
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "armcapd: %s (see --help)\n", e.what());
    return 2;
  }
  if (version) {
    std::printf("armcapd %s\n", armcap::kVersion);
    return 0;
  }
  if (printKeys) {
    std::fputs(formatSettingKeys().c_str(), stdout);
    return 0;
  }
  try {
    if (!checkPath.empty()) {
      const Settings settings = loadSettings(checkPath);
      std::printf("# %s: valid; effective settings:\n%s", checkPath.c_str(),
                  formatSettings(settings).c_str());
      return 0;
    }
    DaemonConfig config;
    if (!configPath.empty()) {
      config = loadConfig(configPath);
    } else if (std::filesystem::exists(kDefaultConfig)) {
      configPath = kDefaultConfig;
      config = loadConfig(configPath);
    }
    if (!stateDir.empty()) config.storage.stateDir = stateDir;
    if (exportId != 0) {
      if (outDir.empty()) return fail("--export needs --out DIR");
      return exportSession(config, exportId, outDir);
    }
    if (list) return listSessions(config);
    if (fingerprint) return printFingerprint(config);
    Appliance appliance(config, configPath);
    return runApplianceWithApi(appliance, config);  // the REST API rides on its loop
  } catch (const ConfigError& e) {
    return fail(e.what());
  } catch (const std::exception& e) {
    return fail(e.what());
  }
}
