# Each area keeps its tests (and its micro-benchmarks) in its own folder.
# gtest_discover_tests gives each test SKIP_REGULAR_EXPRESSION "[  SKIPPED ]"
# (Debian 12's CMake 3.25 does), so a GTEST_SKIP shows in ctest's summary as skipped, not
# passed. System tests get the same from SKIP_RETURN_CODE (system/CMakeLists.txt).
include(GoogleTest)
foreach(area common motion simulator controller system bench fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
