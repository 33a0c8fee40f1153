# Whole-process measurement tools for tools/hexapod bench.
add_executable(hexapod-lcm-latency lcm_latency.cpp)
target_link_libraries(hexapod-lcm-latency PRIVATE hexapod_common hexapod_lcmtypes)
