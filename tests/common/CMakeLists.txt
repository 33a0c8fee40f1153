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
