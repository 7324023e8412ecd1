# algo/signal: resampling, cubic-spline gap filling, zero-phase Butterworth (paper II.B).
armcap_library(algo_signal
  ROOT ${ARMCAP_ALGO_INCLUDE}
  SOURCES resample.cpp gap_fill.cpp butterworth.cpp chain.cpp
)
