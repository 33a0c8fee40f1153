# hexapod-simulator: the thesis robot in ODE with a stiff CVODE ground force.
# hexapod_sim is the library (model, ground force, world, LCM node); the
# executable's main only wires it together. docs/simulator.md explains it.
add_library(hexapod_sim
  src/ground_force.cpp
  src/interpolation.cpp
  src/nvector_kernels.cpp
  src/sim_model.cpp
  src/sim_world.cpp
  src/simulation.cpp
  src/target_validation.cpp
  src/sim_node.cpp
  src/cli.cpp)
target_include_directories(hexapod_sim PUBLIC include)
target_link_libraries(hexapod_sim
  PUBLIC hexapod_common hexapod_messages hexapod_lcmtypes PkgConfig::ODE Eigen3::Eigen
  PRIVATE SUNDIALS::cvodes SUNDIALS::nvecserial_shared CLI11::CLI11)

add_executable(hexapod-simulator app/main.cpp)
target_link_libraries(hexapod-simulator PRIVATE hexapod_sim)
