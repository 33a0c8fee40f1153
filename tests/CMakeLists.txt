# Each area keeps its tests (and its micro-benchmarks) in its own folder.
# gtest_discover_tests gives each test SKIP_REGULAR_EXPRESSION "[  SKIPPED ]"
# (Debian 12's CMake 3.25 does), so a GTEST_SKIP shows in ctest's summary as skipped, not
# passed. System tests get the same from SKIP_RETURN_CODE (system/CMakeLists.txt).
include(GoogleTest)
set(_areas common motion simulator controller system bench fuzz)
# The fuzz preset (clang, libFuzzer with ASan) builds the harnesses only: the
# suites run in the other presets, and under clang's ASan runtime the
# controller tests' replaced operator new kills gtest's test discovery at
# build time (ASan CHECK "tsd_key_inited").
if(HEXAPOD_FUZZ)
  set(_areas fuzz)
endif()
foreach(area ${_areas})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
