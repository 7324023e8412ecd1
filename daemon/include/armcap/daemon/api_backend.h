// armcapd's side of the REST API: the ApiBackend over the Appliance, and running both.
#pragma once

#include <armcap/daemon/api_server.h>
#include <armcap/daemon/appliance.h>
#include <armcap/daemon/config.h>

#include <functional>
#include <memory>
#include <string>

namespace armcap::daemon {

/// Commands go to the appliance's event loop (start/stop/process as the button would; delete
/// checks and deletes the row on the loop so it cannot race a session starting, and removes
/// the session's kept images in between on the calling HTTP worker, off the loop); status is
/// the appliance's snapshot.
/// databasePath: the loop-thread connection delete uses, opened on first use. recordingsDir
/// (DaemonConfig::recordingsPath()): delete removes a session's kept images only inside it.
/// onAcknowledged (may be empty): called on the HTTP worker after the clinic hub's
/// acknowledgement was stored (retention looks then).
std::unique_ptr<ApiBackend> makeApplianceApiBackend(Appliance& appliance, std::string databasePath,
                                                    std::string recordingsDir,
                                                    std::function<void()> onAcknowledged = {});

/// [api] of the configuration as server settings.
ApiSettings apiSettingsFrom(const DaemonConfig& config);

/// Runs the appliance with its REST API and retention ([storage] retention_days, its own
/// thread, started right after the server). Init in order: the server starts as the first
/// command of the event loop, so after storage and the loop exist, with the loop thread's
/// signal mask (SIGTERM reaches only the signalfd) and before READY=1 (which follows the
/// camera's first word, posted later). Tear down in reverse: the server stops after the
/// loop returns. An API that cannot start (port taken, a listen address the box does not
/// have yet, unreadable TLS files) is logged, once per distinct reason, and tried again
/// every 10 s on the loop; the appliance runs on without it meanwhile. Returns the
/// appliance's exit code.
int runApplianceWithApi(Appliance& appliance, const DaemonConfig& config);

}  // namespace armcap::daemon
