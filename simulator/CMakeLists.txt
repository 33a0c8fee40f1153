# hexapod-simulator: the thesis robot in ODE with a stiff CVODE ground force.
# hexapod_sim_core is the physics (model, ground force, world, simulation),
# with no LCM in it: an in-process rollout or a test drives it directly.
# hexapod_sim adds the LCM node (messages, watchdog, command line); the
# executable's main only wires it together. docs/simulator.md explains it.
add_library(hexapod_sim_core
  src/contact_model.cpp
  src/ground_force.cpp
  src/interpolation.cpp
  src/nvector_kernels.cpp
  src/sim_model.cpp
  src/sim_world.cpp
  src/simulation.cpp
  src/terrain.cpp)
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

# The rollout for Python (python/rollout_module.cpp): pybind11 from the tools'
# virtual environment, which tools/hexapod setup fills, built for that
# environment's Python into <build>/python (tools/hexapod_tools/paths.py).
# Not in the sanitizer builds: their runtime cannot be loaded into Python.
set(HEXAPOD_PYTHON "${PROJECT_SOURCE_DIR}/.venv/bin/python" CACHE FILEPATH "Python of the tools' virtual environment")
if(NOT HEXAPOD_SANITIZE AND NOT HEXAPOD_TSAN AND NOT HEXAPOD_FUZZ AND EXISTS "${HEXAPOD_PYTHON}")
  execute_process(COMMAND "${HEXAPOD_PYTHON}" -m pybind11 --cmakedir
                  OUTPUT_VARIABLE _pybind11_dir OUTPUT_STRIP_TRAILING_WHITESPACE
                  RESULT_VARIABLE _pybind11_status ERROR_QUIET)
  if(_pybind11_status EQUAL 0)
    set(Python_EXECUTABLE "${HEXAPOD_PYTHON}")
    set(PYBIND11_FINDPYTHON ON)
    find_package(pybind11 CONFIG REQUIRED PATHS "${_pybind11_dir}" NO_DEFAULT_PATH)
    pybind11_add_module(hexapod_rollout_python MODULE python/rollout_module.cpp)
    set_target_properties(hexapod_rollout_python PROPERTIES OUTPUT_NAME hexapod_rollout
                          LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
    target_link_libraries(hexapod_rollout_python PRIVATE hexapod_rollout)
    # Linked into a shared module: the libraries under it are position independent.
    set_target_properties(hexapod_rollout hexapod_sim_core hexapod_motion hexapod_common
                          PROPERTIES POSITION_INDEPENDENT_CODE ON)
  else()
    message(STATUS "hexapod_rollout (Python): no pybind11 in ${HEXAPOD_PYTHON}; tools/hexapod setup installs it")
  endif()
endif()
