# hexapod-simulator: the thesis robot in ODE with a stiff CVODE ground force.
# hexapod_sim_core is the physics (model, ground force, world, simulation),
# with no LCM in it: an in-process rollout or a test drives it directly.
# hexapod_sim adds the LCM node (messages, watchdog, command line); the
# executable's main only wires it together. docs/simulator.md explains it.
add_library(hexapod_sim_core
  src/ground_force.cpp
  src/interpolation.cpp
  src/nvector_kernels.cpp
  src/sim_model.cpp
  src/sim_world.cpp
  src/simulation.cpp)
target_include_directories(hexapod_sim_core PUBLIC include)
target_link_libraries(hexapod_sim_core
  PUBLIC hexapod_common PkgConfig::ODE Eigen3::Eigen
  PRIVATE SUNDIALS::cvodes SUNDIALS::nvecserial_shared)

add_library(hexapod_sim
  src/target_validation.cpp
  src/sim_node.cpp
  src/cli.cpp)
target_link_libraries(hexapod_sim
  PUBLIC hexapod_sim_core hexapod_messages hexapod_lcmtypes
  PRIVATE CLI11::CLI11)

add_executable(hexapod-simulator app/main.cpp)
target_link_libraries(hexapod-simulator PRIVATE hexapod_sim)

# A rollout: the controller and the physics in one process, no LCM
# (hexapod/sim/rollout.hpp), and its command line.
add_library(hexapod_rollout src/rollout.cpp)
target_link_libraries(hexapod_rollout PUBLIC hexapod_sim_core hexapod_motion)
add_executable(hexapod-rollout app/rollout_main.cpp)
target_link_libraries(hexapod-rollout PRIVATE hexapod_rollout CLI11::CLI11)
