// Regressions of the REST API's answers found by fuzz_api, named after the input.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <string>

#include "api_views.h"  // daemon/api's private views

namespace {

// fuzz_api, corpus/api/crash-error-json-invalid-utf8: "DELETE /api/v1/s\x8d\x1b\x8c..." got a
// 404 whose detail echoes the path; nlohmann's dump() threw type_error 316 on the invalid
// UTF-8 inside the HTTP worker thread, and std::terminate ended armcapd.
TEST(ApiRegression, ErrorJsonReplacesInvalidUtf8) {
  const std::string path = "no route /api/v1/s\x8d\x1b\x8c\x8c\x90ons/2";
  std::string body;
  ASSERT_NO_THROW(body = armcap::daemon::api::errorJson("not found", path));
  const nlohmann::json parsed = nlohmann::json::parse(body);  // valid JSON (and UTF-8) again
  EXPECT_EQ(parsed.at("error"), "not found");
  const std::string detail = parsed.at("detail");
  EXPECT_EQ(detail.rfind("no route /api/v1/s", 0), 0u);
  EXPECT_NE(detail.find("\xef\xbf\xbd"), std::string::npos);  // U+FFFD for the bad bytes
  EXPECT_NE(detail.find("ons/2"), std::string::npos);         // the rest is kept
}

}  // namespace
