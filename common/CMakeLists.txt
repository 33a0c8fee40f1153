# Shared parameters: the config file reader and the leg kinematics that both
# processes use. No LCM, no ODE.
add_library(hexapod_common
  src/build_info.cpp
  src/config.cpp
  src/kinematics.cpp
  src/periodic_loop.cpp)
target_include_directories(hexapod_common PUBLIC include)
target_link_libraries(hexapod_common PUBLIC yaml-cpp)
target_compile_definitions(hexapod_common PRIVATE
  HEXAPOD_DEFAULT_CONFIG="${PROJECT_SOURCE_DIR}/config/hexapod.yaml")

# The build info every executable prints for --build-info (build_info.hpp):
# the flags that decide the arithmetic, as the top-level CMakeLists sets them.
string(TOUPPER "${CMAKE_BUILD_TYPE}" _build_type)
string(STRIP "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_build_type}} -march=${HEXAPOD_ISA} -ffp-contract=off" _flags)
configure_file(src/build_info_values.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/build_info_values.hpp @ONLY)
target_include_directories(hexapod_common PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)

# Checks on received messages, shared by both processes (needs the generated types).
add_library(hexapod_messages src/message_checks.cpp)
target_link_libraries(hexapod_messages PUBLIC hexapod_common hexapod_lcmtypes)
