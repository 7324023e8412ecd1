# algo/ik: constrained inverse kinematics (paper II.C), SLSQP through NLopt (in ik_solver.cpp
# only), analytic gradients from the arm model's Jacobians, torque (2b) from algo_model.
armcap_library(algo_ik ROOT ${ARMCAP_ALGO_INCLUDE}
  SOURCES ik_problem.cpp ik_solver.cpp ik_report.cpp
  PUBLIC algo_model
  PRIVATE NLopt::nlopt)
