# tests/bench: see tests/CMakeLists.txt

# model: forward kinematics, Jacobians, inverse dynamics (ns per call)
armcap_bench(bench_model SOURCES model_bench.cpp LIBS algo_model benchmark::benchmark)

# ik: the constrained IK on 10 s / 60 s / 600 s sessions (time, windows, memory)
armcap_bench(bench_ik SOURCES bench_ik.cpp LIBS algo_ik algo_signal)

# camera: recording write (recorder cost per PNG level) and replay read + decode, 640x480
armcap_bench(bench_replay SOURCES bench_replay.cpp LIBS hal_replay)

# sim: the simulated Kinect, render only (ideal / all effects) and render + PNG write
armcap_bench(bench_sim SOURCES bench_sim.cpp LIBS daemon_pipeline hal_replay opencv_imgcodecs)

# signal: resample + gap fill + filtfilt on 10 s .. 1 h sessions; TRC/CSV read and write
armcap_bench(bench_signal SOURCES bench_signal.cpp LIBS algo_signal daemon_formats)

# vision: tracker per-frame cost and rates vs whole-frame detectMarkers (synthetic or a recording)
armcap_bench(bench_tracker SOURCES bench_tracker.cpp LIBS vision_synthetic_scene algo_vision
             opencv_core opencv_imgcodecs)
# tracking of fast movement: located fraction per marker and speed on the simulator's fast
# protocol with exposure-time motion blur
armcap_bench(bench_fast_tracking SOURCES bench_fast_tracking.cpp LIBS daemon_pipeline hal_sim)

# daemon: armcapd's capture path at 30 fps from the sim (CPU per frame, drops, SQLite batches, RSS)
armcap_bench(bench_daemon SOURCES bench_daemon.cpp LIBS daemon_core)

# api: concurrent clients on status and the session list while armcapd records (p99, drops)
armcap_bench(bench_api SOURCES bench_api.cpp LIBS PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
add_dependencies(bench_api armcapd)

# api under attack: huge header blocks, slowloris (4 / 256), endless chunked bodies beside an
# authenticated client (its p50/p99, failures), armcapd's RSS and peak, capture drops
armcap_bench(bench_api_abuse SOURCES bench_api_abuse.cpp LIBS PkgConfig::HTTPLIB
             nlohmann_json::nlohmann_json)
add_dependencies(bench_api_abuse armcapd)

# vision: `armcap process` throughput on a recording, per stage (decode, tracking, depth, IK)
armcap_bench(bench_process SOURCES bench_process.cpp LIBS daemon_pipeline)

# hub: the clinic dashboard's queries on 50 kiosks x a year of daily sessions (ms, bytes);
# needs a PostgreSQL server (tests/hub/test_postgres.sh start DIR; ARMCAP_TEST_POSTGRES=DIR)
if(TARGET daemon_hub)
  armcap_bench(bench_hub_dashboard SOURCES bench_hub_dashboard.cpp LIBS daemon_hub PkgConfig::LIBPQ)
  # the hub's sync of 50 fake kiosks (armcapd's API over loopback HTTP, generated sessions):
  # first full sync, nightly sync, patient progress, database and table sizes
  armcap_bench(bench_hub_sync SOURCES bench_hub_sync.cpp LIBS daemon_hub daemon_formats algo_metrics
               PkgConfig::LIBPQ PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
endif()
