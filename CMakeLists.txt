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
option(HEXAPOD_WERROR "Warnings in the project's own code are errors (CI turns this on)" OFF)
# One named instruction level for every target, chosen on purpose: a binary
# built on one machine runs on any other of that level, and a lock-step log
# replays bit for bit on any build of the same commit at the same level
# (docs/determinism.md). "native" is the opt-in for the machine at hand.
set(HEXAPOD_ISA "x86-64-v3" CACHE STRING
    "Instruction level: x86-64-v2 (SSE4.2), x86-64-v3 (AVX2+FMA, default), x86-64-v4 (AVX-512) or native")
set_property(CACHE HEXAPOD_ISA PROPERTY STRINGS x86-64-v2 x86-64-v3 x86-64-v4 native)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(HEXAPOD_WERROR)
  add_compile_options(-Werror)
endif()
# Every target gets the same level: Eigen's alignment must agree across the project.
add_compile_options(-march=${HEXAPOD_ISA})
# What "native" resolved to on this machine, for the build info and the logs.
set(HEXAPOD_MARCH ${HEXAPOD_ISA})
if(HEXAPOD_ISA STREQUAL "native" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -march=native -Q --help=target
                  OUTPUT_VARIABLE _target_help ERROR_QUIET)
  if(_target_help MATCHES "-march=[ \t]+([^ \t\n]+)")
    set(HEXAPOD_MARCH "${CMAKE_MATCH_1}")
  endif()
endif()
# A build for a level the CPU lacks dies on its first such instruction with
# SIGILL; say so at configure time instead.
if(NOT HEXAPOD_ISA STREQUAL "native" AND NOT CMAKE_CROSSCOMPILING)
  try_run(_isa_run _isa_compiled ${CMAKE_BINARY_DIR}/isa-check ${PROJECT_SOURCE_DIR}/common/cmake/isa_check.c
          COMPILE_DEFINITIONS -DHEXAPOD_ISA_NAME="${HEXAPOD_ISA}" RUN_OUTPUT_VARIABLE _isa_out)
  if(_isa_compiled AND NOT _isa_run EQUAL 0)
    message(FATAL_ERROR "This CPU does not support ${HEXAPOD_ISA}, the instruction level the build targets. "
                        "Configure with -DHEXAPOD_ISA=x86-64-v2 (cmake --preset v2), or native.")
  endif()
endif()
# No fused multiply-add unless the source asks for one: GCC contracts a*b+c in
# GNU mode and Clang by default, and whether it may changes the last bit of
# every such sum between compilers and levels.
add_compile_options(-ffp-contract=off)
# GCC 12.1-12.2's AVX-512 intrinsics (avx512fintrin.h, reached through Eigen)
# trip its own -Wmaybe-uninitialized on their deliberately undefined values
# (`__m512d __Y = __Y;`), about 20,000 lines per build (GCC PR 105593, fixed
# in 12.3). The header is included first under a pragma scoped to its own lines, so
# the warning stays on for every line of the project's code.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 12.3
   AND CMAKE_CXX_COMPILER_VERSION VERSION_GREATER_EQUAL 12)
  add_compile_options("SHELL:-include ${PROJECT_SOURCE_DIR}/common/cmake/gcc12_avx512_intrinsics.hpp")
endif()
if(HEXAPOD_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options("SHELL:-include ${PROJECT_SOURCE_DIR}/common/cmake/gcc12_sanitizer_regex.hpp")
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
# The executables' command lines (header-only; Debian libcli11-dev).
find_package(CLI11 2.1 REQUIRED CONFIG)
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
# The log: lcm-logger records every run, with a deeper receive queue.
add_subdirectory(tools/logger_queue)
if(HEXAPOD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
