# Each area keeps its tests (and its micro-benchmarks) in its own folder.
include(GoogleTest)
foreach(area common motion simulator controller system bench fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
