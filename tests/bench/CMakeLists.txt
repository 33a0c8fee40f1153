# Whole-process measurement tools for tools/hexapod bench.
add_executable(hexapod-lcm-latency lcm_latency.cpp)
target_link_libraries(hexapod-lcm-latency PRIVATE hexapod_common hexapod_lcmtypes)
# The simulator alone on a recorded target stream (the MuJoCo comparison's other side).
add_executable(hexapod-sim-replay sim_replay.cpp)
target_link_libraries(hexapod-sim-replay PRIVATE hexapod_sim_core)
target_include_directories(hexapod-sim-replay PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
# The ODE model's bodies, hinges and feet, for the URDF's test (tests/python/test_urdf.py).
add_executable(hexapod-robot-probe robot_probe.cpp)
target_link_libraries(hexapod-robot-probe PRIVATE hexapod_sim_core)

if(HEXAPOD_BUILD_BENCHMARKS)
  add_executable(bench_control_loop bench_control_loop.cpp ${PROJECT_SOURCE_DIR}/tests/controller/allocation_counter.cpp)
  target_include_directories(bench_control_loop PRIVATE ${PROJECT_SOURCE_DIR}/tests/controller)
  target_link_libraries(bench_control_loop PRIVATE hexapod_controller_node benchmark::benchmark)
endif()
