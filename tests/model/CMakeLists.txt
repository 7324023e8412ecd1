# tests/model: forward kinematics, Jacobians, anthropometry, inverse dynamics, segment lengths.
armcap_test(test_model_kinematics SOURCES kinematics_test.cpp LIBS algo_model LABELS unit)
armcap_test(test_model_dynamics SOURCES dynamics_test.cpp LIBS algo_model LABELS unit)
armcap_test(test_model_segment_lengths SOURCES segment_lengths_test.cpp LIBS algo_model
            LABELS unit)
armcap_test(test_model_allocation SOURCES allocation_test.cpp LIBS algo_model LABELS unit)
