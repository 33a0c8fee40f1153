# Fuzz harnesses for the config reader, the gait-library loader and the
# message checks. With HEXAPOD_FUZZ (clang) they are libFuzzer binaries; in
# every build their saved corpus runs as regression tests. docs/reliability.md
# says how to fuzz for a chosen time.
set(FUZZ_TARGETS config gait_library messages)
set(FUZZ_LIBS_config hexapod_common)
set(FUZZ_LIBS_gait_library hexapod_motion)
set(FUZZ_LIBS_messages hexapod_controller_node)
foreach(target ${FUZZ_TARGETS})
  add_executable(corpus_${target} fuzz_${target}.cpp corpus_main.cpp)
  target_link_libraries(corpus_${target} PRIVATE ${FUZZ_LIBS_${target}})
  add_test(NAME fuzz_corpus.${target} COMMAND corpus_${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
  set_tests_properties(fuzz_corpus.${target} PROPERTIES LABELS unit)
  if(HEXAPOD_FUZZ)
    add_executable(fuzz_${target} fuzz_${target}.cpp)
    target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(fuzz_${target} PRIVATE ${FUZZ_LIBS_${target}})
  endif()
endforeach()
