# hexapod-controller: a thin process around hexapod_motion.
add_library(hexapod_controller_node
  controller_node.cpp
  controller_loops.cpp)
target_include_directories(hexapod_controller_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hexapod_controller_node PUBLIC hexapod_motion hexapod_messages hexapod_lcmtypes)

add_executable(hexapod-controller main.cpp)
target_link_libraries(hexapod-controller PRIVATE hexapod_controller_node CLI11::CLI11)
