# The LCM schema, generated at build time into the build tree and never
# committed: C++ headers (target hexapod_lcmtypes), a Python package and one
# jar for lcm-spy (target hexapod_lcmtypes_jar).
file(GLOB HEXAPOD_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
set(LCMTYPES_OUT ${CMAKE_BINARY_DIR}/lcmtypes)
set(LCMTYPES_CPP_HEADERS)
set(LCMTYPES_PY_FILES ${LCMTYPES_OUT}/python/hexapod/__init__.py)
set(LCMTYPES_JAVA_FILES)
foreach(lcm_file ${HEXAPOD_LCM_FILES})
  get_filename_component(type_name ${lcm_file} NAME_WE)
  list(APPEND LCMTYPES_CPP_HEADERS ${LCMTYPES_OUT}/cpp/hexapod/${type_name}.hpp)
  list(APPEND LCMTYPES_PY_FILES ${LCMTYPES_OUT}/python/hexapod/${type_name}.py)
  list(APPEND LCMTYPES_JAVA_FILES ${LCMTYPES_OUT}/java/hexapod/${type_name}.java)
endforeach()

add_custom_command(
  OUTPUT ${LCMTYPES_CPP_HEADERS} ${LCMTYPES_PY_FILES} ${LCMTYPES_JAVA_FILES}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${LCMTYPES_OUT}/cpp ${LCMTYPES_OUT}/python ${LCMTYPES_OUT}/java
  COMMAND ${LCM_GEN} --cpp --cpp-std c++11 --cpp-hpath ${LCMTYPES_OUT}/cpp
                     --python --ppath ${LCMTYPES_OUT}/python
                     --java --jpath ${LCMTYPES_OUT}/java
                     ${HEXAPOD_LCM_FILES}
  DEPENDS ${HEXAPOD_LCM_FILES}
  COMMENT "lcm-gen: C++, Python and Java for the hexapod types"
  VERBATIM)

add_custom_target(hexapod_lcmtypes_gen DEPENDS ${LCMTYPES_CPP_HEADERS} ${LCMTYPES_PY_FILES})
add_library(hexapod_lcmtypes INTERFACE)
add_dependencies(hexapod_lcmtypes hexapod_lcmtypes_gen)
target_include_directories(hexapod_lcmtypes INTERFACE ${LCMTYPES_OUT}/cpp)
target_link_libraries(hexapod_lcmtypes INTERFACE PkgConfig::LCM)
# lcm-gen's decoders store each double through an int64_t pointer
# (lcm_coretypes.h, __double_decode_array), which strict aliasing allows GCC
# to ignore. At -O3 it did: a value-initialised joint_targets_t read back the
# zeros it was initialised with, and `--check-log` compared 1 target of 201
# (issue 13). Every user of the generated types turns the assumption off.
target_compile_options(hexapod_lcmtypes INTERFACE -fno-strict-aliasing)

set(HEXAPOD_TYPES_JAR ${LCMTYPES_OUT}/hexapod_types.jar)
add_custom_command(
  OUTPUT ${HEXAPOD_TYPES_JAR}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${LCMTYPES_OUT}/classes
  COMMAND ${CMAKE_COMMAND} -E make_directory ${LCMTYPES_OUT}/classes
  COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -source 8 -target 8 -cp ${LCM_JAR} -d ${LCMTYPES_OUT}/classes ${LCMTYPES_JAVA_FILES}
  COMMAND ${Java_JAR_EXECUTABLE} cf ${HEXAPOD_TYPES_JAR} -C ${LCMTYPES_OUT}/classes .
  DEPENDS ${LCMTYPES_JAVA_FILES}
  COMMENT "javac + jar: hexapod_types.jar for lcm-spy"
  VERBATIM)
add_custom_target(hexapod_lcmtypes_jar ALL DEPENDS ${HEXAPOD_TYPES_JAR})
add_custom_target(hexapod_lcmtypes_python ALL DEPENDS ${LCMTYPES_PY_FILES})

# JSON Schemas of the same types, for MCAP export and the Foxglove bridge
# (tools/hexapod_tools/lcm_jsonschema.py: field names, units from the comments,
# fixed-size arrays as minItems/maxItems). The generator needs only the standard library.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(LCMTYPES_JSONSCHEMA_FILES)
foreach(lcm_file ${HEXAPOD_LCM_FILES})
  get_filename_component(type_name ${lcm_file} NAME_WE)
  list(APPEND LCMTYPES_JSONSCHEMA_FILES ${LCMTYPES_OUT}/jsonschema/hexapod.${type_name}.json)
endforeach()
set(LCM_JSONSCHEMA_GENERATOR ${PROJECT_SOURCE_DIR}/tools/hexapod_tools/lcm_jsonschema.py)
add_custom_command(
  OUTPUT ${LCMTYPES_JSONSCHEMA_FILES}
  COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${PROJECT_SOURCE_DIR}/tools
          ${Python3_EXECUTABLE} -B -m hexapod_tools.lcm_jsonschema --out ${LCMTYPES_OUT}/jsonschema ${HEXAPOD_LCM_FILES}
  COMMAND ${CMAKE_COMMAND} -E touch ${LCMTYPES_JSONSCHEMA_FILES}
  DEPENDS ${HEXAPOD_LCM_FILES} ${LCM_JSONSCHEMA_GENERATOR} ${PROJECT_SOURCE_DIR}/tools/hexapod_tools/schema.py
  COMMENT "lcm_jsonschema: JSON Schemas of the hexapod types"
  VERBATIM)
add_custom_target(hexapod_lcmtypes_jsonschema ALL DEPENDS ${LCMTYPES_JSONSCHEMA_FILES})
set(HEXAPOD_TYPES_JAR ${HEXAPOD_TYPES_JAR} PARENT_SCOPE)
set(HEXAPOD_LCMTYPES_PYTHON_DIR ${LCMTYPES_OUT}/python PARENT_SCOPE)
