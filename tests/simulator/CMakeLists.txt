# Simulator tests (unit: no ODE world and no LCM; integration: the robot in
# ODE, or the LCM node over memq://) and its benchmark.
add_executable(test_simulator_unit
  test_ground_force.cpp
  test_interpolation.cpp)
target_link_libraries(test_simulator_unit PRIVATE hexapod_sim GTest::gtest_main)
gtest_discover_tests(test_simulator_unit PROPERTIES LABELS unit)

add_executable(test_simulator_robot
  test_robot.cpp)
target_link_libraries(test_simulator_robot PRIVATE hexapod_sim_core GTest::gtest_main)
gtest_discover_tests(test_simulator_robot PROPERTIES LABELS integration)

add_executable(test_simulator_lcm
  test_node_lcm.cpp)
target_link_libraries(test_simulator_lcm PRIVATE hexapod_sim GTest::gtest_main)
gtest_discover_tests(test_simulator_lcm PROPERTIES LABELS integration)

# Bit-for-bit repeatability, also with the heap and the stack shifted.
add_executable(test_simulator_determinism
  test_determinism.cpp)
target_include_directories(test_simulator_determinism PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_link_libraries(test_simulator_determinism PRIVATE hexapod_sim_core GTest::gtest_main)
gtest_discover_tests(test_simulator_determinism PROPERTIES LABELS integration)
# Both determinism tests again from other working directories and with a
# larger environment: each moves the stack, and on the AVX-512 machine of
# issue 13 that alone made them fail (from the clone's root, not from the
# test's own build folder).
string(REPEAT "x" 333 _padding)
foreach(where source_root filesystem_root build_root padded_environment)
  set(_dir ${CMAKE_BINARY_DIR})
  set(_env "")
  if(where STREQUAL "source_root")
    set(_dir ${PROJECT_SOURCE_DIR})
  elseif(where STREQUAL "filesystem_root")
    set(_dir /)
  elseif(where STREQUAL "padded_environment")
    set(_env "HEXAPOD_LAYOUT_PADDING=${_padding}")
  endif()
  add_test(NAME Determinism.from_${where} COMMAND test_simulator_determinism WORKING_DIRECTORY ${_dir})
  add_test(NAME LockstepLcm.determinism_from_${where}
           COMMAND test_simulator_lcm --gtest_filter=LockstepLcm.TwoRunsWithTheSameInputsAreBitIdentical
           WORKING_DIRECTORY ${_dir})
  set_tests_properties(Determinism.from_${where} LockstepLcm.determinism_from_${where} PROPERTIES
                       LABELS integration ENVIRONMENT "${_env}")
endforeach()

# The structured mobility against a dense computation from ODE's state.
add_executable(test_simulator_mobility
  test_foot_mobility.cpp)
target_link_libraries(test_simulator_mobility PRIVATE hexapod_sim_core GTest::gtest_main)
gtest_discover_tests(test_simulator_mobility PROPERTIES LABELS integration)

# The physics step against the 1 ms reference, walking the motion library's tripod.
add_executable(test_simulator_tripod
  test_tripod_step.cpp)
target_link_libraries(test_simulator_tripod PRIVATE hexapod_sim_core hexapod_motion GTest::gtest_main)
gtest_discover_tests(test_simulator_tripod PROPERTIES LABELS integration)

if(HEXAPOD_BUILD_BENCHMARKS)
  add_executable(bench_simulator bench_simulator.cpp)
  target_link_libraries(bench_simulator PRIVATE hexapod_sim_core hexapod_motion benchmark::benchmark)
  # Development probe: a config and step against 1 ms on the walking tripod.
  add_executable(probe_tripod probe_tripod.cpp)
  target_link_libraries(probe_tripod PRIVATE hexapod_sim_core hexapod_motion)
  target_include_directories(probe_tripod PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
endif()

# A fall is a fall (issue 14, item 5): the body and the leg links on the ground,
# counted; nothing but the feet touches it in a normal stand or walk.
add_executable(test_simulator_falls test_falls.cpp)
target_include_directories(test_simulator_falls PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_link_libraries(test_simulator_falls PRIVATE hexapod_sim_core hexapod_motion GTest::gtest_main)
gtest_discover_tests(test_simulator_falls PROPERTIES LABELS integration)

# Nothing allocates in the step loop (operator new and malloc counted).
add_executable(test_simulator_allocations test_allocations.cpp ${PROJECT_SOURCE_DIR}/tests/controller/allocation_counter.cpp)
target_include_directories(test_simulator_allocations PRIVATE ${PROJECT_SOURCE_DIR}/tests/controller)
target_link_libraries(test_simulator_allocations PRIVATE hexapod_sim_core hexapod_motion GTest::gtest_main)
gtest_discover_tests(test_simulator_allocations PROPERTIES LABELS integration)

# Checkpoints: a Simulation, the controller and a rollout restarted at any
# control period continue bit for bit (issue 16, item 1); restoring allocates nothing.
add_executable(test_simulator_checkpoint test_checkpoint.cpp ${PROJECT_SOURCE_DIR}/tests/controller/allocation_counter.cpp)
target_include_directories(test_simulator_checkpoint PRIVATE ${PROJECT_SOURCE_DIR}/tests/controller ${PROJECT_SOURCE_DIR}/tests/support)
target_link_libraries(test_simulator_checkpoint PRIVATE hexapod_rollout GTest::gtest_main)
gtest_discover_tests(test_simulator_checkpoint PROPERTIES LABELS integration)

# A physics step's cost is bounded: the ground integrator's worst step over
# straight and turning walks takes few roots and CVODE steps, and never falls back.
add_executable(test_simulator_step_cost test_step_cost.cpp)
target_include_directories(test_simulator_step_cost PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_link_libraries(test_simulator_step_cost PRIVATE hexapod_rollout GTest::gtest_main)
gtest_discover_tests(test_simulator_step_cost PROPERTIES LABELS integration)

# Every touchdown is a step: a physics step with a touchdown or lift-off is
# retaken in substeps, so no foot lands twice in a cycle (docs/simulator.md "Contact events").
add_executable(test_simulator_contact_events test_contact_events.cpp)
target_include_directories(test_simulator_contact_events PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_link_libraries(test_simulator_contact_events PRIVATE hexapod_rollout GTest::gtest_main)
gtest_discover_tests(test_simulator_contact_events PROPERTIES LABELS integration)

# Leg failure in the simulator (issue 15, item 4): limp, locked, restored, no fall, checkpointed.
add_executable(test_simulator_leg_failure test_leg_failure.cpp)
target_link_libraries(test_simulator_leg_failure PRIVATE hexapod_sim_core GTest::gtest_main)
gtest_discover_tests(test_simulator_leg_failure PROPERTIES LABELS unit)

# Steps and heightfields (issue 15, item 3): the height function, its
# statistics and tangent planes; the robot walking over them.
add_executable(test_simulator_terrain test_terrain.cpp)
target_link_libraries(test_simulator_terrain PRIVATE hexapod_sim_core GTest::gtest_main)
gtest_discover_tests(test_simulator_terrain PROPERTIES LABELS unit)
add_executable(test_simulator_terrain_walk test_terrain_walk.cpp)
target_include_directories(test_simulator_terrain_walk PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_link_libraries(test_simulator_terrain_walk PRIVATE hexapod_rollout GTest::gtest_main)
gtest_discover_tests(test_simulator_terrain_walk PROPERTIES LABELS integration)
