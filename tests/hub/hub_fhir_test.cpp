// armcap-hub's FHIR export (fhir_export.h, `armcap-hub --fhir UID`) of a session stored in the
// real PostgreSQL of the fixture, held to the FHIR R4 rules for every element it uses:
// Bundle (type, bdl-7 unique fullUrls, urn:uuid form), Patient, Device (deviceName.type's
// value set), Observation (status and category value sets, code with system and code,
// valueQuantity with a UCUM system and code, obs-6/obs-7, effectivePeriod as R4 dateTimes,
// SNOMED CT body sites with laterality, subject and device references resolving inside the
// Bundle), and the general rule that no element is empty or null (ele-1). The values are the
// stored ones, exactly.
#include <armcap/daemon/hub/fhir_export.h>
#include <armcap/daemon/hub/hub_database.h>

#include "test_postgres.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>

using namespace armcap::daemon;
using namespace armcap::test;
using nlohmann::json;

namespace {

const std::string kUid = "6f1c2b9e-3d4a-4e5f-8a7b-9c0d1e2f3a4b";

// A processed session of a left arm: joints and four measures, one of them undefined (NaN)
// and one within the camera's noise (movement units).
PulledSession processedSession() {
  PulledSession s;
  s.info.uid = kUid;
  s.info.id = 3;
  s.info.changeNumber = 9;
  s.info.state = SessionState::Done;
  s.info.startedAt = "2026-12-12T07:01:02Z";
  s.info.duration_s = 95.25;
  s.subjectJson = R"({"side": "left", "height_m": 1.62})";
  s.result.emplace();
  s.result->joints = {{"shoulder_flexion", 3.5, 121.25, 117.75, 88.5},
                      {"shoulder_abduction", -2.0, 40.0, 42.0, 31.0},
                      {"shoulder_rotation", -20.0, 15.0, 35.0, kMissing},
                      {"elbow_flexion", 10.0, 95.0, 85.0, 120.0}};
  SessionMetricsRow m;
  m.status = "ok";
  m.reliableFraction = 0.9;
  m.movements = 6;
  m.measuredMovements = 5;
  m.measures = {{"movement_time", 1.875, 0.2, 5},
                {"peak_speed", 0.6125, 0.05, 5},
                {"movement_units", 1.0, kMissing, 5},
                {"shoulder_flexion_rom", 98.5, 4.0, 5},
                {"sparc", kMissing, kMissing, 0}};
  s.result->metrics = m;
  return s;
}

// --- FHIR R4 rules for the elements the export uses -----------------------------------------

// R4 dateTime (datatypes.html#dateTime), and instant (a dateTime to the second with a zone).
const std::regex kDateTime(
    R"(([0-9]([0-9]([0-9][1-9]|[1-9]0)|[1-9]00)|[1-9]000)(-(0[1-9]|1[0-2])(-(0[1-9]|[1-2][0-9]|3[0-1])(T([01][0-9]|2[0-3]):[0-5][0-9]:([0-5][0-9]|60)(\.[0-9]+)?(Z|(\+|-)((0[0-9]|1[0-3]):[0-5][0-9]|14:00)))?)?)?)");
const std::regex kInstant(
    R"(([0-9]([0-9]([0-9][1-9]|[1-9]0)|[1-9]00)|[1-9]000)-(0[1-9]|1[0-2])-(0[1-9]|[1-2][0-9]|3[0-1])T([01][0-9]|2[0-3]):[0-5][0-9]:([0-5][0-9]|60)(\.[0-9]+)?(Z|(\+|-)((0[0-9]|1[0-3]):[0-5][0-9]|14:00)))");
const std::regex kUrnUuid(R"(urn:uuid:[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12})");
// code: no leading/trailing whitespace, single internal spaces.
const std::regex kCode(R"([^\s]+( [^\s]+)*)");

// ele-1 and the JSON form's rules: no null, no empty string, array or object anywhere.
void expectNothingEmpty(const json& j, const std::string& path) {
  if (j.is_null()) ADD_FAILURE() << path << ": null";
  if (j.is_string() && j.get<std::string>().empty()) ADD_FAILURE() << path << ": empty string";
  if ((j.is_array() || j.is_object()) && j.empty()) ADD_FAILURE() << path << ": empty";
  if (j.is_array())
    for (std::size_t i = 0; i < j.size(); ++i) expectNothingEmpty(j[i], path + "[" + std::to_string(i) + "]");
  if (j.is_object())
    for (const auto& [key, value] : j.items()) expectNothingEmpty(value, path + "." + key);
}

void expectCodeableConcept(const json& cc, const std::string& path) {
  ASSERT_TRUE(cc.is_object()) << path;
  ASSERT_TRUE(cc.contains("coding") || cc.contains("text")) << path;
  for (const json& coding : cc.value("coding", json::array())) {
    ASSERT_TRUE(coding["system"].is_string()) << path << ": coding without system";
    EXPECT_EQ(coding["system"].get<std::string>().find_first_of(" \t"), std::string::npos) << path;
    ASSERT_TRUE(coding["code"].is_string()) << path << ": coding without code";
    EXPECT_TRUE(std::regex_match(coding["code"].get<std::string>(), kCode)) << path << ": " << coding;
  }
}

// The UCUM codes the export may use, each checked against the UCUM specification by hand:
// deg (plane angle), s, m/s, %, mm, deg/s, 1 (dimensionless), {count} (an annotation of 1).
const std::set<std::string> kUcumCodes = {"deg", "deg/s", "s", "m/s", "%", "mm", "1", "{count}"};

// SNOMED CT body structures: shoulder and elbow region, each side.
const std::map<std::string, std::string> kSites = {
    {"91774008", "right shoulder"}, {"91775009", "left shoulder"},
    {"368149001", "right elbow"}, {"368148009", "left elbow"}};

// Checks the Bundle against the rules above; byUrl: its entries by fullUrl.
void checkR4Bundle(const json& b, std::map<std::string, json>& byUrl) {
  expectNothingEmpty(b, "Bundle");
  EXPECT_EQ(b["resourceType"], "Bundle");
  const std::set<std::string> bundleTypes = {"document", "message", "transaction",
                                             "transaction-response", "batch", "batch-response",
                                             "history", "searchset", "collection"};
  EXPECT_TRUE(bundleTypes.count(b.value("type", ""))) << b["type"];
  EXPECT_TRUE(std::regex_match(b.value("timestamp", ""), kInstant)) << b["timestamp"];
  EXPECT_EQ(b["identifier"]["system"], "urn:ietf:rfc:3986");
  for (const json& e : b["entry"]) {
    const std::string url = e.value("fullUrl", "");
    EXPECT_TRUE(std::regex_match(url, kUrnUuid)) << url;
    EXPECT_FALSE(byUrl.count(url)) << "bdl-7: fullUrl " << url << " twice";
    byUrl[url] = e["resource"];
  }
  for (const auto& [url, r] : byUrl) {
    const std::string type = r.value("resourceType", "");
    ASSERT_TRUE(type == "Patient" || type == "Device" || type == "Observation") << type;
    for (const json& id : r.value("identifier", json::array()))
      EXPECT_TRUE(id["system"].is_string() && id["value"].is_string()) << id;
    if (type == "Device") {
      const std::set<std::string> nameTypes = {"udi-label-name", "user-friendly-name",
                                               "patient-reported-name", "manufacturer-name",
                                               "model-name", "other"};
      for (const json& n : r["deviceName"]) {
        EXPECT_TRUE(n["name"].is_string());
        EXPECT_TRUE(nameTypes.count(n.value("type", ""))) << n;
      }
    }
    if (type != "Observation") continue;
    const std::set<std::string> statuses = {"registered", "preliminary", "final", "amended",
                                            "corrected", "cancelled", "entered-in-error", "unknown"};
    EXPECT_TRUE(statuses.count(r.value("status", ""))) << r["status"];
    ASSERT_TRUE(r.contains("code")) << url;
    expectCodeableConcept(r["code"], url + ".code");
    for (const json& c : r["category"]) {
      expectCodeableConcept(c, url + ".category");
      for (const json& coding : c["coding"]) {
        EXPECT_EQ(coding["system"], "http://terminology.hl7.org/CodeSystem/observation-category");
        const std::set<std::string> categories = {"social-history", "vital-signs", "imaging",
                                                  "laboratory", "procedure", "survey", "exam",
                                                  "therapy", "activity"};
        EXPECT_TRUE(categories.count(coding.value("code", ""))) << coding;
      }
    }
    // obs-6: dataAbsentReason only without a value; the export always has a value.
    ASSERT_TRUE(r.contains("valueQuantity")) << url;
    EXPECT_FALSE(r.contains("dataAbsentReason")) << url;
    const json& q = r["valueQuantity"];
    EXPECT_TRUE(q["value"].is_number()) << q;
    EXPECT_EQ(q["system"], "http://unitsofmeasure.org") << q;  // qty-3: a code needs a system
    EXPECT_TRUE(kUcumCodes.count(q.value("code", ""))) << q;
    EXPECT_TRUE(q["unit"].is_string()) << q;
    const json& p = r["effectivePeriod"];
    EXPECT_TRUE(std::regex_match(p.value("start", ""), kDateTime)) << p;
    EXPECT_TRUE(std::regex_match(p.value("end", ""), kDateTime)) << p;
    EXPECT_LE(p.value("start", ""), p.value("end", "")) << "per-1: start after end";
    if (r.contains("bodySite")) {
      expectCodeableConcept(r["bodySite"], url + ".bodySite");
      for (const json& coding : r["bodySite"]["coding"]) {
        EXPECT_EQ(coding["system"], "http://snomed.info/sct");
        EXPECT_TRUE(kSites.count(coding.value("code", ""))) << coding;
      }
    }
    // References resolve inside the Bundle, to the right kind of resource.
    const std::string subject = r["subject"].value("reference", "");
    ASSERT_TRUE(byUrl.count(subject)) << subject;
    EXPECT_EQ(byUrl[subject]["resourceType"], "Patient");
    const std::string device = r["device"].value("reference", "");
    ASSERT_TRUE(byUrl.count(device)) << device;
    EXPECT_EQ(byUrl[device]["resourceType"], "Device");
  }
}

// The Observation with this armcap code, or null.
json observation(const std::map<std::string, json>& entries, const std::string& code) {
  for (const auto& [url, r] : entries)
    if (r["resourceType"] == "Observation" && r["code"]["coding"][0]["code"] == code) return r;
  return nullptr;
}

}  // namespace

TEST(HubFhir, AStoredSessionExportsAsAnR4BundleWithTheStoredValues) {
  ARMCAP_REQUIRE_TEST_POSTGRES(server);
  const std::string conn = freshDatabase(server, "hub_fhir");
  HubDatabase db(conn);
  HubKiosk k;
  k.name = "ann";
  k.patient = "Ann B.";
  k.url = "http://127.0.0.1:1";
  db.registerKiosk(k);
  db.storeSession("ann", db.beginPull("ann", "demand", 0), processedSession());
  const std::optional<HubSessionExport> stored = db.sessionExport(kUid);
  ASSERT_TRUE(stored);
  EXPECT_FALSE(db.sessionExport("6f1c2b9e-3d4a-4e5f-8a7b-9c0d1e2f3a4c"));
  EXPECT_EQ(stored->startedAt, "2026-12-12T07:01:02.000Z");
  EXPECT_EQ(stored->endedAt, "2026-12-12T07:02:37.250Z");  // + 95.25 s
  EXPECT_EQ(stored->side, "left");

  const std::string text = fhirBundleJson(*stored, "2026-12-20T03:00:00Z");
  const json bundle = json::parse(text);
  std::map<std::string, json> entries;
  checkR4Bundle(bundle, entries);
  ASSERT_FALSE(HasFatalFailure());
  // 1 Patient, 1 Device, 4 ranges, 3 peak velocities (rotation's is unknown), 4 medians
  // (sparc has none).
  EXPECT_EQ(entries.size(), 2u + 4u + 3u + 4u);
  EXPECT_TRUE(observation(entries, "median.sparc").is_null());
  EXPECT_TRUE(observation(entries, "joint_peak_velocity.shoulder_rotation").is_null());

  const json range = observation(entries, "joint_range.shoulder_flexion");
  ASSERT_FALSE(range.is_null());
  EXPECT_EQ(range["valueQuantity"]["value"].get<double>(), 117.75);
  EXPECT_EQ(range["valueQuantity"]["code"], "deg");
  EXPECT_EQ(range["bodySite"]["coding"][0]["code"], "91775009");  // left shoulder
  EXPECT_EQ(range["effectivePeriod"]["start"], "2026-12-12T07:01:02.000Z");
  const json elbow = observation(entries, "joint_peak_velocity.elbow_flexion");
  ASSERT_FALSE(elbow.is_null());
  EXPECT_EQ(elbow["valueQuantity"]["code"], "deg/s");
  EXPECT_EQ(elbow["bodySite"]["coding"][0]["code"], "368148009");  // left elbow
  const json speed = observation(entries, "median.peak_speed");
  ASSERT_FALSE(speed.is_null());
  EXPECT_EQ(speed["valueQuantity"]["value"].get<double>(), 0.6125);
  EXPECT_EQ(speed["valueQuantity"]["code"], "m/s");
  EXPECT_FALSE(speed.contains("bodySite"));  // the hand's path: no joint
  const json units = observation(entries, "median.movement_units");
  ASSERT_FALSE(units.is_null());
  EXPECT_EQ(units["valueQuantity"]["code"], "{count}");
  EXPECT_NE(units["note"][0]["text"].get<std::string>().find("noise"), std::string::npos);
  EXPECT_EQ(speed["note"][0]["text"], "Median over 5 measured movements.");

  // The same session exported again carries the same identities.
  std::map<std::string, json> again;
  checkR4Bundle(json::parse(fhirBundleJson(*stored, "2026-12-21T03:00:00Z")), again);
  std::set<std::string> first, second;
  for (const auto& [url, r] : entries) first.insert(url);
  for (const auto& [url, r] : again) second.insert(url);
  EXPECT_EQ(first, second);

  // The command line: the same Bundle to a file, one clear line for what it cannot export.
  const std::string dir = ::testing::TempDir() + "hub_fhir_cli_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  {
    std::ofstream config(dir + "/hub.toml");
    config << "[hub]\ndatabase = \"" << conn << "\"\n";
  }
  const std::string hub = std::string(ARMCAP_BINARY_DIR) + "/daemon/hub/armcap-hub --config " + dir + "/hub.toml";
  ASSERT_EQ(std::system((hub + " --fhir " + kUid + " --out " + dir + "/bundle.json").c_str()), 0);
  std::ifstream in(dir + "/bundle.json");
  const json written = json::parse(in);
  EXPECT_EQ(written["entry"], bundle["entry"]);
  EXPECT_TRUE(std::regex_match(written["timestamp"].get<std::string>(), kInstant));
  auto exitCode = [&](const std::string& args) {
    const int status = std::system((hub + " " + args + " 2>" + dir + "/err").c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  EXPECT_EQ(exitCode("--fhir 6f1c2b9e-3d4a-4e5f-8a7b-9c0d1e2f3a4c"), 1);  // not held
  EXPECT_EQ(exitCode("--fhir not-a-uid"), 2);
  EXPECT_EQ(exitCode("--out x.json"), 2);  // --out without --fhir
  runSql(conn, "UPDATE sessions SET state = 'queued'");
  EXPECT_EQ(exitCode("--fhir " + kUid), 1);  // not processed yet
  std::ifstream err(dir + "/err");
  const std::string message((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
  EXPECT_NE(message.find("not processed yet"), std::string::npos) << message;
  std::filesystem::remove_all(dir);
}
