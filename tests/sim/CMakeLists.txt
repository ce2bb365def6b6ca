# tests/sim/: the simulated accelerometer and rig.
inclino_gtest(sim_unit_tests unit SOURCES sim_test.cpp LIBS inclino_sim)
