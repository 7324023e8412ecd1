# tests/model: forward kinematics, Jacobians, anthropometry, inverse dynamics, segment lengths.
armcap_test(test_model_kinematics SOURCES kinematics_test.cpp LIBS algo_model LABELS unit)
