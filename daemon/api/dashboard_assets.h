// The dashboard's files (daemon/api/dashboard/), embedded at build time by embed_assets.cmake.
#pragma once

#include <cstddef>

namespace armcap::daemon::api {

struct DashboardAsset {
  const char* path;         ///< URL path: "/index.html", "/app.js", "/style.css"
  const char* contentType;  ///< with charset
  const char* data;         ///< the file's bytes (not NUL-terminated text: use size)
  size_t size;
};

extern const DashboardAsset kDashboardAssets[];
extern const size_t kDashboardAssetCount;

}  // namespace armcap::daemon::api
