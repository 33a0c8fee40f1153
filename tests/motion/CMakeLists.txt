# Motion core tests (issue 3). Everything here is a fast unit test.
add_executable(motion_test
  kinematics_test.cpp
  gait_demo_test.cpp
  approximator_test.cpp
  dmp_test.cpp
  dmp_period_test.cpp
  cpg_test.cpp
  feedback_test.cpp
  gait_library_test.cpp
  controller_test.cpp
  checkpoint_test.cpp
  determinism_test.cpp
  steering_test.cpp
  leg_failure_test.cpp)
target_link_libraries(motion_test PRIVATE hexapod_motion GTest::gtest_main)
target_include_directories(motion_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_compile_definitions(motion_test PRIVATE HEXAPOD_TRAIN_EXE="$<TARGET_FILE:hexapod-train>")
add_dependencies(motion_test hexapod-train)
gtest_discover_tests(motion_test PROPERTIES LABELS unit)

# Its own binary: it replaces the global operator new, and links the copy of
# the library built with assertions on, so that Eigen's malloc check fires.
add_executable(motion_realtime_test realtime_test.cpp)
target_link_libraries(motion_realtime_test PRIVATE hexapod_motion_checked GTest::gtest_main)
gtest_discover_tests(motion_realtime_test PROPERTIES LABELS unit)

if(HEXAPOD_BUILD_BENCHMARKS)
  add_executable(motion_benchmarks motion_benchmarks.cpp)
  target_link_libraries(motion_benchmarks PRIVATE hexapod_motion benchmark::benchmark)
  # Instructions per tick under callgrind, and a bit-for-bit output hash to
  # compare commits (docs/motion-benchmarks.md).
  add_executable(motion_tick_driver tick_driver.cpp)
  target_link_libraries(motion_tick_driver PRIVATE hexapod_motion CLI11::CLI11)
endif()
