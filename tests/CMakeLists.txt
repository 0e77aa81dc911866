# Integration and end-to-end replay tests (module tests live in modules/<name>/test/).
add_library(maploc_catch_main STATIC catch_main.cpp)
target_link_libraries(maploc_catch_main PUBLIC Catch2::Catch2)
# GCC 12 with sanitizers reports a maybe-uninitialized false positive inside <regex> of Catch2.
target_compile_options(maploc_catch_main PRIVATE -Wno-maybe-uninitialized)

if(MAPLOC_BUILD_TESTS)
  # Bad input through the real executable.
  maploc_add_test(integration_test SOURCES cli_bad_input_test.cpp DEPS maploc_runtime opencv_imgcodecs)
  add_dependencies(integration_test maploc)

  # Two processes over udpm:// in a private network namespace, recorded by lcm-logger.
  get_filename_component(_venv "${CMAKE_SOURCE_DIR}/.venv" ABSOLUTE)
  if(DEFINED ENV{MAPLOC_VENV})
    set(_venv "$ENV{MAPLOC_VENV}")
  endif()
  add_test(NAME integration:multiprocess_udpm_netns
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/multiprocess_udpm.sh $<TARGET_FILE:maploc> ${CMAKE_SOURCE_DIR}
            ${CMAKE_BINARY_DIR}/tests/multiprocess ${_venv} ${CMAKE_BINARY_DIR}/lcmtypes)
  set_tests_properties(integration:multiprocess_udpm_netns PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 180)
endif()

if(MAPLOC_BUILD_TESTS)
  add_test(NAME integration:sigint_clean_shutdown
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sigint_shutdown.sh $<TARGET_FILE:maploc> ${CMAKE_BINARY_DIR}/tests/sigint)
  set_tests_properties(integration:sigint_clean_shutdown PROPERTIES TIMEOUT 60)
endif()

if(MAPLOC_BUILD_TESTS)
  # The parameter mechanism: every parameter struct round-trips through YAML; strict rejection.
  # The cores are linked so a core's struct joins the round trip with one line (AllParams).
  maploc_add_test(params_test SOURCES params_test.cpp
    DEPS maploc_runtime maploc_common maploc_camera maploc_vo maploc_placerec maploc_map maploc_mcl
         maploc_mcl_pathmap maploc_landmarks maploc_graph)

endif()
