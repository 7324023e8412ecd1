// bench_hub_dashboard: the clinic dashboard's three queries on a clinic-sized database: the
// patients at a glance (every kiosk, its trends and adherence), one patient's progress (a
// year of daily sessions) and one 10-minute session's angles (18000 samples at 30 Hz).
// Prints the median and largest time of each over the runs and the answer's size.
//
//   tests/hub/test_postgres.sh start DIR
//   ARMCAP_TEST_POSTGRES=DIR bench_hub_dashboard [--kiosks N] [--days N] [--runs N]
//
// The sessions are generated in SQL (generate_series) with the rows armcap-hub stores: five
// session measures and four joint summaries each, 18000 angle rows for one of them.
#include "../hub/test_postgres.h"

#include <armcap/daemon/hub/hub_database.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

using namespace armcap::test;
using armcap::daemon::HubDatabase;

namespace {

struct Timing {
  double median_ms = 0, max_ms = 0;
  size_t bytes = 0;
};

Timing timeIt(int runs, const std::function<std::string()>& query) {
  std::vector<double> ms;
  size_t bytes = 0;
  for (int i = 0; i < runs; ++i) {
    const auto start = std::chrono::steady_clock::now();
    bytes = query().size();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  }
  std::sort(ms.begin(), ms.end());
  return {ms[ms.size() / 2], ms.back(), bytes};
}

}  // namespace

int main(int argc, char** argv) {
  int kiosks = 50, days = 365, runs = 9;
  for (int i = 1; i + 1 < argc; i += 2) {
    const int value = std::atoi(argv[i + 1]);
    if (std::strcmp(argv[i], "--kiosks") == 0) kiosks = std::clamp(value, 1, 1000);
    else if (std::strcmp(argv[i], "--days") == 0) days = std::clamp(value, 1, 3650);
    else if (std::strcmp(argv[i], "--runs") == 0) runs = std::clamp(value, 1, 1000);
    else {
      std::fprintf(stderr, "bench_hub_dashboard: unknown option %s\n", argv[i]);
      return 2;
    }
  }
  const TestPostgres server = testPostgres();
  if (!server.skipped.empty() || !server.error.empty()) {
    std::fprintf(stderr, "bench_hub_dashboard: %s%s\n", server.skipped.c_str(), server.error.c_str());
    return 1;
  }
  const std::string conn = freshDatabase(server, "hub_bench_dashboard");
  { HubDatabase schema(conn); }  // the hub's own migrations
  const auto fillStart = std::chrono::steady_clock::now();
  const std::string k = std::to_string(kiosks), d = std::to_string(days);
  runSql(conn, "INSERT INTO kiosks(name, patient, url, last_success_at, status, status_at)"
               " SELECT 'k' || n, 'Patient ' || n, 'https://10.77.0.' || n || ':8080', now(),"
               " '{\"state\": \"idle\", \"fault\": \"\"}', now() FROM generate_series(1, " + k + ") n");
  runSql(conn, "INSERT INTO sessions(uid, kiosk, kiosk_session_id, change_number, state, started_at,"
               " duration_s, sample_count, end_reason, cut_short, camera, error)"
               " SELECT gen_random_uuid(), 'k' || n, day, day, 'done', now() - day * interval '1 day',"
               " 600, 18000, 'button', false, 'sim', ''"
               " FROM generate_series(1, " + k + ") n, generate_series(1, " + d + ") day");
  runSql(conn, "INSERT INTO session_measures SELECT uid, m, 50 + random() * 10, 2, 8 FROM sessions,"
               " unnest(ARRAY['shoulder_flexion_rom', 'elbow_flexion_rom', 'movement_time', 'sparc',"
               " 'shoulder_displacement']) m");
  runSql(conn, "INSERT INTO joint_summary SELECT uid, j, 0, 90, 90, 120 FROM sessions,"
               " unnest(ARRAY['shoulder_flexion', 'shoulder_abduction', 'shoulder_rotation',"
               " 'elbow_flexion']) j");
  const std::string uid = queryValue(conn, "SELECT uid FROM sessions WHERE kiosk = 'k1' ORDER BY started_at DESC LIMIT 1");
  runSql(conn, "INSERT INTO angles SELECT '" + uid + "', s, s / 30.0, 40 * sin(s / 30.0), 20, 5,"
               " 90 - 30 * cos(s / 30.0) FROM generate_series(0, 17999) s");
  runSql(conn, "ANALYZE");
  const double fill_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - fillStart).count();

  HubDatabase db(conn);
  const Timing patients = timeIt(runs, [&] { return db.patientsJson(86400); });
  const Timing progress = timeIt(runs, [&] { return *db.patientJson("k1"); });
  const Timing session = timeIt(runs, [&] { return *db.sessionJson(uid); });
  std::printf("database: %d kiosks x %d daily sessions = %d sessions, filled in %.1f s, %s\n",
              kiosks, days, kiosks * days, fill_s,
              queryValue(conn, "SELECT pg_size_pretty(pg_database_size(current_database()))").c_str());
  std::printf("%-28s %10s %10s %12s\n", "query", "median ms", "max ms", "answer bytes");
  std::printf("%-28s %10.1f %10.1f %12zu\n", "patients at a glance", patients.median_ms, patients.max_ms, patients.bytes);
  std::printf("%-28s %10.1f %10.1f %12zu\n", "one patient's progress", progress.median_ms, progress.max_ms, progress.bytes);
  std::printf("%-28s %10.1f %10.1f %12zu\n", "one session (18000 samples)", session.median_ms, session.max_ms, session.bytes);
  if (!std::getenv("KEEP")) runSql(server.connection, "DROP DATABASE hub_bench_dashboard WITH (FORCE)");
  return 0;
}
