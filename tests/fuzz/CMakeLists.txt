# Fuzz targets (libFuzzer): one LLVMFuzzerTestOneInput per reader of outside input. With
# -DMAPLOC_FUZZ=ON (clang, its own build folder; scripts/fuzz) each becomes fuzz/fuzz_<name>
# instrumented with -fsanitize=fuzzer,address,undefined. In every other build each becomes
# tests/fuzz_replay_<name>, run by ctest over its committed seed corpus (corpus/<name>/) and the
# inputs that once failed it (regressions/<name>/), so the normal and sanitizer suites keep them.
set(MAPLOC_FUZZ_TARGETS messages lcm_log config osm g2o placedb)
set(_fuzz_deps_messages maploc_runtime maploc_lcmtypes)
set(_fuzz_deps_lcm_log maploc_runtime)
set(_fuzz_deps_config maploc_runtime maploc_map maploc_graph)
set(_fuzz_deps_osm maploc_map)
set(_fuzz_deps_g2o maploc_graph)
set(_fuzz_deps_placedb maploc_placerec)

if(MAPLOC_FUZZ)
  add_custom_target(maploc_fuzz)
endif()
foreach(t ${MAPLOC_FUZZ_TARGETS})
  set(_inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
    list(APPEND _inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
  endif()
  if(MAPLOC_FUZZ)
    add_executable(fuzz_${t} fuzz_${t}.cpp)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    set_target_properties(fuzz_${t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
    target_link_libraries(fuzz_${t} PRIVATE ${_fuzz_deps_${t}})
    add_dependencies(maploc_fuzz fuzz_${t})
  elseif(MAPLOC_BUILD_TESTS)
    add_executable(fuzz_replay_${t} fuzz_${t}.cpp replay_main.cpp)
    set_target_properties(fuzz_replay_${t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
    target_link_libraries(fuzz_replay_${t} PRIVATE ${_fuzz_deps_${t}})
    add_test(NAME fuzz_replay:${t} COMMAND fuzz_replay_${t} ${_inputs})
  endif()
endforeach()

# The bounds checks of the generated decoders that the messages target made necessary.
if(NOT MAPLOC_FUZZ)
  maploc_add_test(decode_guard_test SOURCES decode_guard_test.cpp DEPS maploc_runtime maploc_lcmtypes)
endif()
