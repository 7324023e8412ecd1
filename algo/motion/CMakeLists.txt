# algo/motion: the paper's protocol (Fig. 3) as minimum-jerk joint trajectories, simulated
# subjects from anthropometric ratios. Feeds the simulator; pure like all of algo.
armcap_library(algo_motion ROOT ${ARMCAP_ALGO_INCLUDE}
  SOURCES motion.cpp
  PUBLIC algo_model)
