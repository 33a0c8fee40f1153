# hexapod_motion: the movement-primitive core (issue 3). Plain C++17 on Eigen:
# gait demonstration -> function approximator (ELANFIS, LWR baseline) ->
# rhythmic DMP -> coupled CPG -> gait library -> controller step. No LCM, no ODE.
set(HEXAPOD_MOTION_SOURCES
  src/gait_demo.cpp
  src/elanfis.cpp
  src/lwr.cpp
  src/function_approximator.cpp
  src/rhythmic_dmp.cpp
  src/cpg.cpp
  src/sensory_feedback.cpp
  src/steering.cpp
  src/gait_schedule.cpp
  src/gait_library.cpp
  src/locomotion_controller.cpp)
add_library(hexapod_motion ${HEXAPOD_MOTION_SOURCES})
target_include_directories(hexapod_motion PUBLIC include)
target_link_libraries(hexapod_motion PUBLIC hexapod_common Eigen3::Eigen)
# Eigen's malloc check must be compiled into the library too (and identically in
# every user, for the ODR), so that the real-time tests can arm it.
target_compile_definitions(hexapod_motion PUBLIC EIGEN_RUNTIME_NO_MALLOC)

if(HEXAPOD_BUILD_TESTS)
  # The same sources with assertions on even in Release: Eigen reports a
  # forbidden allocation through eigen_assert, which NDEBUG compiles away.
  # Only the real-time test links this copy (tests/motion).
  add_library(hexapod_motion_checked STATIC ${HEXAPOD_MOTION_SOURCES})
  target_include_directories(hexapod_motion_checked PUBLIC include)
  target_link_libraries(hexapod_motion_checked PUBLIC hexapod_common Eigen3::Eigen)
  target_compile_definitions(hexapod_motion_checked PUBLIC EIGEN_RUNTIME_NO_MALLOC)
  target_compile_options(hexapod_motion_checked PUBLIC -UNDEBUG)
endif()

# Offline trainer: writes the gait library file the controller loads.
add_executable(hexapod-train src/hexapod_train_main.cpp)
target_link_libraries(hexapod-train PRIVATE hexapod_motion CLI11::CLI11)
