# The controller: first its math library (demonstration -> training -> gait
# library -> controller step, no LCM), then the thin process around it.
add_subdirectory(motion)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/main.cpp)
  add_subdirectory(src)
endif()
