// A processed session's outcome measures as an HL7 FHIR R4 Bundle, for a clinic's record
// system (daemon/hub/hub.md, "FHIR export").
#pragma once

#include <armcap/daemon/hub/hub_database.h>

#include <string>

namespace armcap::daemon {

/// The Bundle (type "collection") as JSON text: one Patient (the kiosk's patient label), one
/// Device (the kiosk), and one Observation per measure with a value: each joint's range of
/// motion and peak angular velocity over the session, and the session median of every
/// per-movement measure (metrics.json). Each Observation: status final, category exam, the
/// measure's armcap code, a UCUM valueQuantity, the SNOMED CT body site with laterality for
/// joint measures, the session's start and end as effectivePeriod, subject and device.
/// Resources are named by urn:uuid fullUrls derived from the session's uid (UUID v5), so a
/// second export of the same session carries the same identities. exportedAt is the Bundle's
/// timestamp (an R4 instant, "2026-12-20T03:00:00Z").
std::string fhirBundleJson(const HubSessionExport& session, const std::string& exportedAt);

}  // namespace armcap::daemon
