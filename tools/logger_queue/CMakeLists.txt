# Loaded into lcm-logger, which is built without the project's flags: a
# sanitizer runtime or an ISA the logger's process was not started with must
# not come in with it, so this directory drops the inherited options.
set_property(DIRECTORY PROPERTY COMPILE_OPTIONS -O2 -Wall -Wextra $<$<BOOL:${HEXAPOD_WERROR}>:-Werror>)
set_property(DIRECTORY PROPERTY LINK_OPTIONS "")
add_library(lcm_logger_queue MODULE lcm_logger_queue.c)
target_link_libraries(lcm_logger_queue PRIVATE PkgConfig::LCM ${CMAKE_DL_LIBS})
set_target_properties(lcm_logger_queue PROPERTIES PREFIX "lib" LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
