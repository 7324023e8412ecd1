// bench_api: many concurrent clients on status and the session list while armcapd records
// from the simulator; prints latency percentiles and whether capture lost any frame.
//
//   bench_api [--clients N] [--seconds S] [--baseline S] [--max-requests N]
//
// Loopback only (the daemon it starts listens on 127.0.0.1, port 0). Bounded: at most
// --max-requests requests and --seconds of load. Phase 1 records --baseline seconds with no
// HTTP load, phase 2 records while the clients hammer; the capture rates are compared.
#include "../api/api_daemon.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <vector>

using armcap::test::ApiDaemon;
using armcap::test::sleepFor;
using json = nlohmann::json;

namespace {

struct Options {
  int clients = 16;
  double seconds = 30;
  double baseline_s = 10;
  long maxRequests = 2000000;
};

struct Latencies {
  std::vector<double> status_ms, list_ms;
  long errors = 0;
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(p / 100.0 * (v.size() - 1) + 0.5));
  return v[k];
}

json getJson(httplib::Client& cli, const std::string& path) {
  const auto res = cli.Get(path);
  if (!res || res->status != 200) throw std::runtime_error("GET " + path + " failed");
  return json::parse(res->body);
}

// Records for seconds (with or without load) and returns {samples stored, duration_s}.
struct Recorded {
  int64_t id = 0;
  double samples = 0;
  double duration_s = 0;
};

Recorded record(ApiDaemon& daemon, double seconds, const std::function<void()>& during) {
  auto cli = daemon.client();
  const auto started = cli->Post("/api/v1/sessions/start", "", "application/json");
  if (!started || started->status != 201) throw std::runtime_error("start refused");
  Recorded r;
  r.id = json::parse(started->body)["session_id"];
  if (during)
    during();
  else
    sleepFor(seconds);
  const auto stopped = cli->Post("/api/v1/sessions/stop", "", "application/json");
  if (!stopped || stopped->status != 200) throw std::runtime_error("stop refused");
  const json s = getJson(*cli, "/api/v1/sessions/" + std::to_string(r.id))["session"];
  r.samples = s["samples"].get<double>();
  r.duration_s = s["duration_s"].get<double>();
  return r;
}

void printRow(const char* name, const std::vector<double>& v, double seconds) {
  std::printf("%-22s %9zu %9.0f %8.2f %8.2f %8.2f %8.2f\n", name, v.size(), v.size() / seconds,
              percentile(v, 50), percentile(v, 90), percentile(v, 99),
              v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()));
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--clients"))
      o.clients = std::max(1, std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--seconds"))
      o.seconds = std::min(600.0, std::atof(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--baseline"))
      o.baseline_s = std::atof(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--max-requests"))
      o.maxRequests = std::atol(argv[i + 1]);
    else {
      std::fprintf(stderr, "bench_api: unknown option %s\n", argv[i]);
      return 2;
    }
  }
  ApiDaemon daemon("bench");
  daemon.schedule = "23:58-23:59";  // keep the job thread out of the measurement
  if (!daemon.start()) {
    std::fprintf(stderr, "bench_api: armcapd did not start:\n%s", daemon.log().c_str());
    return 1;
  }
  if (!daemon.waitUntilIdle()) {
    std::fprintf(stderr, "bench_api: armcapd never became idle with its camera up:\n%s",
                 daemon.log().c_str());
    return 1;
  }
  try {
    auto cli = daemon.client();
    const json before = getJson(*cli, "/api/v1/status");
    Recorded quiet;
    if (o.baseline_s > 0) quiet = record(daemon, o.baseline_s, nullptr);

    Latencies all;
    std::mutex mutex;
    std::atomic<long> issued{0};
    const auto loaded = record(daemon, o.seconds, [&] {
      const auto deadline =
          std::chrono::steady_clock::now() + std::chrono::duration<double>(o.seconds);
      std::vector<std::thread> threads;
      for (int c = 0; c < o.clients; ++c)
        threads.emplace_back([&, c] {
          Latencies mine;
          auto client = daemon.client();
          for (long n = 0; std::chrono::steady_clock::now() < deadline && issued++ < o.maxRequests;
               ++n) {
            const bool list = (n + c) % 2 == 1;
            const auto t0 = std::chrono::steady_clock::now();
            const auto res = client->Get(list ? "/api/v1/sessions?limit=50" : "/api/v1/status");
            const double ms =
                std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                    .count();
            if (!res || res->status != 200) ++mine.errors;
            (list ? mine.list_ms : mine.status_ms).push_back(ms);
          }
          std::lock_guard<std::mutex> lock(mutex);
          all.status_ms.insert(all.status_ms.end(), mine.status_ms.begin(), mine.status_ms.end());
          all.list_ms.insert(all.list_ms.end(), mine.list_ms.begin(), mine.list_ms.end());
          all.errors += mine.errors;
        });
      for (auto& t : threads) t.join();
    });
    const json after = getJson(*cli, "/api/v1/status");

    std::printf(
        "bench_api: %d clients x %.0f s on 127.0.0.1 (4 API workers), armcapd recording "
        "from the simulated Kinect (30 fps)\n\n",
        o.clients, o.seconds);
    std::printf("%-22s %9s %9s %8s %8s %8s %8s\n", "endpoint", "requests", "req/s", "p50 ms",
                "p90 ms", "p99 ms", "max ms");
    printRow("GET /api/v1/status", all.status_ms, o.seconds);
    printRow("GET /api/v1/sessions", all.list_ms, o.seconds);
    std::vector<double> both = all.status_ms;
    both.insert(both.end(), all.list_ms.begin(), all.list_ms.end());
    printRow("both", both, o.seconds);
    std::printf("errors (non-200 or no answer): %ld\n\n", all.errors);
    std::printf("%-26s %10s %10s %10s\n", "capture", "samples", "seconds", "rate Hz");
    if (o.baseline_s > 0)
      std::printf("%-26s %10.0f %10.2f %10.2f\n", "no HTTP load", quiet.samples, quiet.duration_s,
                  quiet.duration_s > 0 ? (quiet.samples - 1) / quiet.duration_s : 0.0);
    std::printf("%-26s %10.0f %10.2f %10.2f\n", "under HTTP load", loaded.samples,
                loaded.duration_s,
                loaded.duration_s > 0 ? (loaded.samples - 1) / loaded.duration_s : 0.0);
    std::printf("samples dropped by the writer: %llu (before %llu)\n",
                static_cast<unsigned long long>(after["samples_dropped"].get<uint64_t>()),
                static_cast<unsigned long long>(before["samples_dropped"].get<uint64_t>()));
    std::printf("frames captured during the run: %llu\n",
                static_cast<unsigned long long>(after["frames_captured"].get<uint64_t>() -
                                                before["frames_captured"].get<uint64_t>()));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_api: %s\n%s", e.what(), daemon.log().c_str());
    return 1;
  }
  return daemon.terminate() == 0 ? 0 : 1;
}
