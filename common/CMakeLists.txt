# Shared parameters: the config file reader and the leg kinematics that both
# processes use. No LCM, no ODE.
add_library(hexapod_common
  src/config.cpp
  src/kinematics.cpp
  src/periodic_loop.cpp)
target_include_directories(hexapod_common PUBLIC include)
target_link_libraries(hexapod_common PUBLIC yaml-cpp)
target_compile_definitions(hexapod_common PRIVATE
  HEXAPOD_DEFAULT_CONFIG="${PROJECT_SOURCE_DIR}/config/hexapod.yaml")

# Checks on received messages, shared by both processes (needs the generated types).
add_library(hexapod_messages src/message_checks.cpp)
target_link_libraries(hexapod_messages PUBLIC hexapod_common hexapod_lcmtypes)
