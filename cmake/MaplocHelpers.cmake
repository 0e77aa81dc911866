# Project-wide helpers: warnings, sanitizers, libraries and tests in one shape for every module.

function(maploc_setup_warnings_and_sanitizers)
  add_compile_options(-Wall -Wextra)
  if(MAPLOC_WERROR)
    add_compile_options(-Werror)
  endif()
  if(MAPLOC_SANITIZE)
    string(REPLACE "," ";" _sans "${MAPLOC_SANITIZE}")
    foreach(s ${_sans})
      if(NOT s MATCHES "^(address|undefined|thread|leak)$")
        message(FATAL_ERROR "MAPLOC_SANITIZE: unknown sanitizer '${s}' (expected address,undefined or thread)")
      endif()
    endforeach()
    add_compile_options(-fsanitize=${MAPLOC_SANITIZE} -fno-omit-frame-pointer -g)
    add_link_options(-fsanitize=${MAPLOC_SANITIZE})
  endif()
  if(MAPLOC_FUZZ)
    # libFuzzer ships with clang only. Everything is instrumented for coverage (fuzzer-no-link) and
    # checked by ASan+UBSan; a UB report aborts so that libFuzzer keeps the input.
    if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
      message(FATAL_ERROR "MAPLOC_FUZZ needs clang (CXX=clang++ CC=clang; scripts/fuzz), not ${CMAKE_CXX_COMPILER_ID}")
    endif()
    if(MAPLOC_SANITIZE)
      message(FATAL_ERROR "MAPLOC_FUZZ brings its own sanitizers (address,undefined): leave MAPLOC_SANITIZE empty")
    endif()
    add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g
                        -fsanitize-ignorelist=${PROJECT_SOURCE_DIR}/tests/fuzz/sanitizer_ignore.txt)
    add_link_options(-fsanitize=address,undefined)
  endif()
endfunction()

# maploc_add_library(NAME SOURCES ... [DEPS ...]): a static library with include/ as public headers.
function(maploc_add_library name)
  cmake_parse_arguments(A "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${A_SOURCES})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(${name} PUBLIC ${A_DEPS})
endfunction()

# maploc_add_adapter(NAME DIR SOURCES ... [DEPS ...]): a module's node adapter (DIR node) or its
# commands, benchmarks and plots (DIR tools): a static library whose folder holds its headers.
function(maploc_add_adapter name dir)
  cmake_parse_arguments(A "" "" "SOURCES;DEPS" ${ARGN})
  list(TRANSFORM A_SOURCES PREPEND ${dir}/)
  add_library(${name} STATIC ${A_SOURCES})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/${dir})
  target_link_libraries(${name} PUBLIC ${A_DEPS} maploc_build_paths)
endfunction()

# maploc_add_test(NAME SOURCES ... [DEPS ...]): a Catch2 v2 test executable whose test cases
# are registered one by one with ctest. Tests find bundled data through MAPLOC_SOURCE_DIR (maploc/common/build_paths.hpp).
function(maploc_add_test name)
  if(NOT MAPLOC_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(A "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${A_SOURCES})
  target_link_libraries(${name} PRIVATE maploc_catch_main ${A_DEPS} maploc_build_paths)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  catch_discover_tests(${name} TEST_PREFIX "${name}:" WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
    PROPERTIES ENVIRONMENT "LCM_DEFAULT_URL=memq://")
endfunction()
