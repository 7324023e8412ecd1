// Internal to armcap-hub: the clinic dashboard's files (daemon/hub/dashboard/ and the kiosk's
// style sheet), embedded at build time by daemon/api/embed_assets.cmake.
#pragma once

#include "dashboard_assets.h"  // daemon/api: DashboardAsset

namespace armcap::daemon::api {

extern const DashboardAsset kHubDashboardAssets[];
extern const size_t kHubDashboardAssetCount;

}  // namespace armcap::daemon::api
