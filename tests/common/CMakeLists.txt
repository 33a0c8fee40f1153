add_executable(test_common test_config.cpp test_lcm_types.cpp test_periodic_loop.cpp)
target_link_libraries(test_common PRIVATE hexapod_messages GTest::gtest_main)
gtest_discover_tests(test_common PROPERTIES LABELS unit)

# The shared LCM test vector, printed by C++ and by Java; pytest compares both
# with Python's encoding (tests/python/test_lcm_types.py).
add_executable(hexapod_lcm_vectors lcm_vectors_main.cpp)
target_link_libraries(hexapod_lcm_vectors PRIVATE hexapod_lcmtypes)
set(LCM_VECTORS_CLASSES ${CMAKE_BINARY_DIR}/tests/java)
add_custom_command(
  OUTPUT ${LCM_VECTORS_CLASSES}/LcmVectors.class ${LCM_VECTORS_CLASSES}/SpyTypeCheck.class
  COMMAND ${CMAKE_COMMAND} -E make_directory ${LCM_VECTORS_CLASSES}
  COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -cp ${HEXAPOD_TYPES_JAR}:${LCM_JAR} -d ${LCM_VECTORS_CLASSES}
          ${CMAKE_CURRENT_SOURCE_DIR}/LcmVectors.java ${CMAKE_CURRENT_SOURCE_DIR}/SpyTypeCheck.java
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/LcmVectors.java ${CMAKE_CURRENT_SOURCE_DIR}/SpyTypeCheck.java ${HEXAPOD_TYPES_JAR}
  VERBATIM)
add_custom_target(lcm_vectors_java ALL DEPENDS ${LCM_VECTORS_CLASSES}/LcmVectors.class)

# The build log stays clean, and clean for a reason (issue 13): the project's
# flags on Eigen's vectorised code give no diagnostic at all, and a warning in
# project code still fails a -Werror build. Both compile one file with the
# flags every target gets.
get_directory_property(_directory_options DIRECTORY ${PROJECT_SOURCE_DIR} COMPILE_OPTIONS)
set(_project_options "")
foreach(_option IN LISTS _directory_options)
  if(_option MATCHES "^SHELL:(.*)")  # CMake's marker for an option of several words
    separate_arguments(_words UNIX_COMMAND "${CMAKE_MATCH_1}")
    list(APPEND _project_options ${_words})
  else()
    list(APPEND _project_options ${_option})
  endif()
endforeach()
set(_probe_compile ${CMAKE_CXX_COMPILER} ${_project_options} -O3 -std=c++17 -isystem ${EIGEN3_INCLUDE_DIR}
    -c ${CMAKE_CURRENT_SOURCE_DIR}/warning_probe.cpp -o /dev/null)
add_test(NAME Build.EigenUnderTheProjectFlagsGivesNoDiagnostic COMMAND ${_probe_compile} -Werror)
set_tests_properties(Build.EigenUnderTheProjectFlagsGivesNoDiagnostic PROPERTIES
                     LABELS unit FAIL_REGULAR_EXPRESSION "warning|error")
add_test(NAME Build.AWarningInProjectCodeFailsAWerrorBuild COMMAND ${_probe_compile} -Werror -DHEXAPOD_PROBE_WARNING)
set_tests_properties(Build.AWarningInProjectCodeFailsAWerrorBuild PROPERTIES
                     LABELS unit PASS_REGULAR_EXPRESSION "warning_probe.cpp:[0-9]+:[0-9]+: error: [^ ]*uninitialised[^ ]* (may be|is) used uninitialized")
