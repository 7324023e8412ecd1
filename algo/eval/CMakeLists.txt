# algo/eval: RMS / NRMS / Pearson r agreement of joint angles (the paper's Table I).
armcap_library(algo_eval
  ROOT ${ARMCAP_ALGO_INCLUDE}
  SOURCES eval.cpp
)
