# tests/signal: the marker signal chain (unit) and its scipy comparison (golden).
armcap_test(test_signal
  SOURCES test_resample.cpp test_gap_fill.cpp test_chain.cpp
  LIBS algo_signal
  LABELS unit
)
armcap_test(test_signal_golden
  SOURCES test_butterworth.cpp test_chain_golden.cpp
  LIBS algo_signal
  LABELS golden
)
