// fhirBundleJson: a stored session's measures as a FHIR R4 collection Bundle (hub.md).
#include <armcap/daemon/hub/fhir_export.h>

#include <armcap/algo/metrics.h>

#include <nlohmann/json.hpp>
#include <openssl/sha.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string_view>

namespace armcap::daemon {
namespace {

using nlohmann::json;

// armcap's own code system for what it measures: no LOINC or SNOMED CT code names these
// kinematic measures as armcap defines them (algo/metrics.h, algo/kinematics.md).
constexpr const char* kMeasureSystem = "https://armcap.invalid/fhir/CodeSystem/measure";
constexpr const char* kKioskSystem = "https://armcap.invalid/fhir/kiosk";
constexpr const char* kUcum = "http://unitsofmeasure.org";
constexpr const char* kSnomed = "http://snomed.info/sct";

// 16 bytes of a textual UUID; throws for anything else.
std::array<unsigned char, 16> uuidBytes(const std::string& text) {
  std::array<unsigned char, 16> out{};
  std::size_t n = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '-') continue;
    const auto hex = [](char c) -> int {
      if (c >= '0' && c <= '9') return c - '0';
      if (c >= 'a' && c <= 'f') return c - 'a' + 10;
      if (c >= 'A' && c <= 'F') return c - 'A' + 10;
      return -1;
    };
    const int hi = hex(text[i]), lo = i + 1 < text.size() ? hex(text[i + 1]) : -1;
    if (hi < 0 || lo < 0 || n == 16) throw std::invalid_argument("not a UUID: " + text);
    out[n++] = static_cast<unsigned char>(hi * 16 + lo);
    ++i;
  }
  if (n != 16) throw std::invalid_argument("not a UUID: " + text);
  return out;
}

// RFC 9562 UUID version 5 (SHA-1, name-based) of name in the namespace of the session's uid,
// as the urn:uuid fullUrl of a Bundle entry.
std::string derivedUrn(const std::array<unsigned char, 16>& space, std::string_view name) {
  std::string input(reinterpret_cast<const char*>(space.data()), space.size());
  input += name;
  unsigned char digest[SHA_DIGEST_LENGTH];
  SHA1(reinterpret_cast<const unsigned char*>(input.data()), input.size(), digest);
  digest[6] = static_cast<unsigned char>((digest[6] & 0x0f) | 0x50);
  digest[8] = static_cast<unsigned char>((digest[8] & 0x3f) | 0x80);
  char text[64];
  std::snprintf(text, sizeof text,
                "urn:uuid:%02x%02x%02x%02x-%02x%02x-%02x%02x-%02x%02x-%02x%02x%02x%02x%02x%02x",
                digest[0], digest[1], digest[2], digest[3], digest[4], digest[5], digest[6],
                digest[7], digest[8], digest[9], digest[10], digest[11], digest[12], digest[13],
                digest[14], digest[15]);
  return text;
}

// algo/metrics.h's unit words -> UCUM (case-sensitive codes).
std::string ucumCode(const std::string& unit) {
  if (unit == "s" || unit == "m/s" || unit == "%" || unit == "deg" || unit == "deg/s" ||
      unit == "mm")
    return unit;
  if (unit == "count") return "{count}";
  if (unit == "ratio" || unit == "dimensionless" || unit == "r") return "1";
  throw std::logic_error("fhir export: no UCUM code for the unit \"" + unit + "\"");
}

// SNOMED CT body structures with laterality: shoulder region and elbow region.
json bodySite(const std::string& joint, const std::string& side) {
  const bool shoulder = joint.rfind("shoulder", 0) == 0, elbow = joint.rfind("elbow", 0) == 0;
  if ((!shoulder && !elbow) || (side != "right" && side != "left")) return nullptr;
  struct Site {
    const char* code;
    const char* display;
  };
  const Site site = shoulder ? (side == "right" ? Site{"91774008", "Structure of right shoulder region"}
                                                : Site{"91775009", "Structure of left shoulder region"})
                             : (side == "right" ? Site{"368149001", "Right elbow region structure"}
                                                : Site{"368148009", "Left elbow region structure"});
  return {{"coding", json::array({{{"system", kSnomed}, {"code", site.code}, {"display", site.display}}})},
          {"text", side + (shoulder ? " shoulder" : " elbow")}};
}

std::string jointTitle(const std::string& joint) {
  std::string title = joint;
  for (char& c : title)
    if (c == '_') c = ' ';
  if (!title.empty()) title[0] = static_cast<char>(title[0] - 'a' + 'A');
  return title;
}

}  // namespace

std::string fhirBundleJson(const HubSessionExport& s, const std::string& exportedAt) {
  const auto space = uuidBytes(s.uid);
  const std::string patientUrn = derivedUrn(space, "patient"), deviceUrn = derivedUrn(space, "device");
  json entries = json::array();
  entries.push_back(
      {{"fullUrl", patientUrn},
       {"resource",
        {{"resourceType", "Patient"},
         {"identifier", json::array({{{"system", kKioskSystem}, {"value", s.kiosk}}})},
         {"name", json::array({{{"text", s.patient}}})}}}});
  entries.push_back(
      {{"fullUrl", deviceUrn},
       {"resource",
        {{"resourceType", "Device"},
         {"identifier", json::array({{{"system", kKioskSystem}, {"value", s.kiosk}}})},
         {"deviceName",
          json::array({{{"name", "armcap kiosk " + s.kiosk}, {"type", "user-friendly-name"}}})},
         {"type", {{"text", "RGB-D arm motion-capture kiosk (armcap)"}}}}}});

  auto observation = [&](const std::string& code, const std::string& display, double value,
                         const std::string& unit, const json& site, const std::string& note) {
    if (!std::isfinite(value)) return;
    json resource = {
        {"resourceType", "Observation"},
        {"status", "final"},
        {"category",
         json::array({{{"coding",
                        json::array({{{"system",
                                       "http://terminology.hl7.org/CodeSystem/observation-category"},
                                      {"code", "exam"},
                                      {"display", "Exam"}}})}}})},
        {"code",
         {{"coding", json::array({{{"system", kMeasureSystem}, {"code", code}, {"display", display}}})},
          {"text", display}}},
        {"subject", {{"reference", patientUrn}}},
        {"effectivePeriod", {{"start", s.startedAt}, {"end", s.endedAt}}},
        {"valueQuantity",
         {{"value", value}, {"unit", unit}, {"system", kUcum}, {"code", ucumCode(unit)}}},
        {"device", {{"reference", deviceUrn}}}};
    if (!site.is_null()) resource["bodySite"] = site;
    if (!note.empty()) resource["note"] = json::array({{{"text", note}}});
    entries.push_back({{"fullUrl", derivedUrn(space, "observation/" + code)}, {"resource", resource}});
  };

  for (const JointSummary& j : s.joints) {
    const json site = bodySite(j.joint, s.side);
    observation("joint_range." + j.joint, jointTitle(j.joint) + ": range of motion over the session",
                j.range_deg, "deg", site, "");
    observation("joint_peak_velocity." + j.joint,
                jointTitle(j.joint) + ": peak angular velocity over the session",
                j.peakVelocity_degps, "deg/s", site, "");
  }
  if (s.metrics) {
    for (const SessionMetricsRow::Summary& m : s.metrics->measures) {
      const std::optional<algo::Measure> measure = algo::measureNamed(m.measure);
      if (!measure) continue;  // a measure of a newer kiosk: no unit known here
      const algo::MeasureInfo& info = algo::measureInfo(*measure);
      std::string note = "Median over " + std::to_string(m.movements) + " measured movement" +
                         (m.movements == 1 ? "" : "s") + ".";
      if (algo::withinNoise(*measure, m.median))
        note += " Within the camera's own noise: the value says more about the sensor than about "
                "the movement.";
      observation("median." + m.measure, std::string(info.description) + " (session median)",
                  m.median, info.unit, bodySite(m.measure, s.side), note);
    }
  }
  const json bundle = {{"resourceType", "Bundle"},
                       {"identifier", {{"system", "urn:ietf:rfc:3986"}, {"value", "urn:uuid:" + s.uid}}},
                       {"type", "collection"},
                       {"timestamp", exportedAt},
                       {"entry", entries}};
  return bundle.dump(2) + "\n";
}

}  // namespace armcap::daemon
