# daemon/formats: TRC, Vicon CSV, angles.csv, OpenSim .mot and the measure catalogue of
# metrics.json (daemon/armcap/cli.md).
armcap_library(daemon_formats
  ROOT ${ARMCAP_DAEMON_INCLUDE}
  SOURCES text_io.cpp trc.cpp angles.cpp measure_catalogue.cpp
  PUBLIC algo_signal
  PRIVATE algo_metrics nlohmann_json::nlohmann_json
)
