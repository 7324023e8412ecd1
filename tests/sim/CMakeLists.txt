# tests/sim: the simulated Kinect (hal_sim), the protocol (algo_motion), the scene adapter
# and camera factory (daemon_pipeline), and the measurement of real Kinect frames.
armcap_test(test_sim_motion SOURCES motion_test.cpp LIBS algo_motion LABELS unit)
armcap_test(test_sim_render SOURCES render_test.cpp LIBS hal_sim LABELS unit)
