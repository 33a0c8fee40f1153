cmake_minimum_required(VERSION 3.20)
project(hexapod VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HEXAPOD_BUILD_TESTS "Build the GoogleTest suite" ON)
option(HEXAPOD_BUILD_BENCHMARKS "Build the Google Benchmark micro-benchmarks" ON)
option(HEXAPOD_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
option(HEXAPOD_TSAN "Build with the thread sanitizer" OFF)
option(HEXAPOD_FUZZ "Build the libFuzzer harnesses (clang only)" OFF)
option(HEXAPOD_NATIVE_ARCH "Compile for this machine's CPU (-march=native): AVX2 and FMA halve the controller step" ON)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
# The stack is built where it runs (the robot's computer, the desk machine, CI),
# never shipped as binaries, so it may use the whole instruction set. Every
# target gets the same flag: Eigen's alignment must agree across the project.
if(HEXAPOD_NATIVE_ARCH)
  add_compile_options(-march=native)
endif()
if(HEXAPOD_SANITIZE)
  # -fno-sanitize=vptr: UBSan's vptr check reports LCM's own lcm-cpp-impl.hpp
  # (Debian's 1.3.1, a header we compile but do not own) on the first message
  # of every subscription; every other UBSan check stays on and aborts.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=vptr -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(HEXAPOD_FUZZ)
  # Coverage instrumentation everywhere; the harnesses link libFuzzer itself.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(HEXAPOD_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

# Dependencies: found, never vendored.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(SUNDIALS REQUIRED)
# CVODES: CVODE's integrator with quadrature states (the step's impulse).
if(NOT TARGET SUNDIALS::cvodes)
  add_library(SUNDIALS::cvodes ALIAS SUNDIALS::cvodes_shared)
endif()
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)
pkg_get_variable(ODE_PRECISION ode precision)
if(NOT ODE_PRECISION STREQUAL "dDOUBLE")
  message(FATAL_ERROR "ODE must be built in double precision (pkg-config says '${ODE_PRECISION}')")
endif()
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
find_program(LCM_GEN lcm-gen REQUIRED)
find_file(LCM_JAR lcm.jar PATHS /usr/share/java REQUIRED)
find_package(Java REQUIRED COMPONENTS Development)
if(HEXAPOD_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(HEXAPOD_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# Executables land in one place so tools/hexapod can find them.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# The data path: schema and shared parameters, then the controller (its math
# library first), then the simulator, then the tests.
add_subdirectory(lcmtypes)
add_subdirectory(common)
add_subdirectory(controller)
add_subdirectory(simulator)
if(HEXAPOD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
