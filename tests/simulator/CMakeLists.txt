# Simulator tests (unit: no ODE world or no LCM; integration: the robot, or the
# LCM node over memq://) and its benchmark.
add_executable(test_simulator_unit
  test_ground_force.cpp)
target_link_libraries(test_simulator_unit PRIVATE hexapod_sim GTest::gtest_main)
gtest_discover_tests(test_simulator_unit PROPERTIES LABELS unit)
