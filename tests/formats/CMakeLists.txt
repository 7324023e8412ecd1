# tests/formats: TRC, Vicon CSV, angles.csv and .mot readers and writers (unit).
armcap_test(test_formats
  SOURCES test_trc.cpp test_angles.cpp test_mutations.cpp
  LIBS daemon_formats
  LABELS unit
)
