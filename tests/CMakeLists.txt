# Integration and end-to-end replay tests (module tests live in modules/<name>/test/).
add_library(maploc_catch_main STATIC catch_main.cpp)
target_link_libraries(maploc_catch_main PUBLIC Catch2::Catch2)
# Helpers shared by the test executables (maploc/testing/...).
target_include_directories(maploc_catch_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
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

  # A memq chain watched from other processes through the bus export (udpm in a private netns).
  add_test(NAME integration:bus_export_netns
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bus_export_netns.sh $<TARGET_FILE:maploc> ${CMAKE_SOURCE_DIR}
            ${CMAKE_BINARY_DIR}/tests/bus_export ${_venv})
  set_tests_properties(integration:bus_export_netns PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)

  # Degradation of the filter (place recognition stalled, camera dropout, VO frames LOST) on the
  # bundled 60 s of KITTI 07: the fault table's rows, scored against ground truth.
  add_test(NAME integration:degradation_kitti07
    COMMAND ${_venv}/bin/python ${CMAKE_SOURCE_DIR}/tools/faults/fault_table.py --maploc $<TARGET_FILE:maploc>
            --lcmtypes ${CMAKE_BINARY_DIR}/lcmtypes --data ${CMAKE_CURRENT_SOURCE_DIR}/data/kitti_07_600
            --work ${CMAKE_BINARY_DIR}/tests/degradation --only "place recognition stalled|camera dropout|VO frames failed")
  set_tests_properties(integration:degradation_kitti07 PROPERTIES TIMEOUT 300)

  # The along / cross-track split of tools/sweep/along_cross.py on a synthetic arc.
  add_test(NAME tools:along_cross_self_test
    COMMAND ${_venv}/bin/python ${CMAKE_SOURCE_DIR}/tools/sweep/along_cross.py --self-test)
endif()

if(MAPLOC_BUILD_TESTS)
  # `maploc view`: state and raw HTTP in-process; the page in headless Chromium over a log and
  # live over udpm in a private network namespace (skipped without chromium / namespaces).
  maploc_add_test(view_test SOURCES view_test.cpp DEPS maploc_view)
  foreach(_mode log udpm)
    add_test(NAME integration:view_browser_${_mode}
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/view_browser.sh ${_mode} $<TARGET_FILE:maploc> ${CMAKE_SOURCE_DIR}
              ${CMAKE_BINARY_DIR}/tests/view_${_mode})
    set_tests_properties(integration:view_browser_${_mode} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 240)
  endforeach()
endif()

if(MAPLOC_BUILD_TESTS)
  add_test(NAME integration:sigint_clean_shutdown
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sigint_shutdown.sh $<TARGET_FILE:maploc> ${CMAKE_BINARY_DIR}/tests/sigint)
  set_tests_properties(integration:sigint_clean_shutdown PROPERTIES TIMEOUT 60)
endif()

if(MAPLOC_BUILD_TESTS)
  # The parameter mechanism: every parameter struct round-trips through YAML; strict rejection.
  # The cores and nodes are linked so a struct joins the round trip with one line (AllParams).
  maploc_add_test(params_test SOURCES params_test.cpp
    DEPS maploc_runtime maploc_common maploc_camera maploc_vo maploc_placerec maploc_map maploc_mcl
         maploc_mcl_pathmap maploc_landmarks maploc_graph maploc_sim
         maploc_camera_node maploc_vo_node maploc_landmarks_node maploc_graph_node)

  # The cores' transitive link closure, written at configure time (this directory is added last,
  # so every target exists) and checked with a scan of the cores' sources by core_boundary.cmake.
  set(_maploc_cores maploc_common maploc_camera maploc_vo maploc_placerec maploc_map maploc_mcl
      maploc_mcl_pathmap maploc_landmarks maploc_graph)
  set(_closure "")
  foreach(_core IN LISTS _maploc_cores)
    set(_seen "")
    set(_entries "")
    set(_todo "${_core}")
    set(_via_${_core} "${_core}")
    while(_todo)
      list(POP_FRONT _todo _t)
      if(_t IN_LIST _seen)
        continue()
      endif()
      list(APPEND _seen "${_t}")
      if(NOT _t STREQUAL _core)
        list(APPEND _entries "${_t}=${_via_${_t}}")
      endif()
      if(NOT TARGET "${_t}")
        continue()
      endif()
      get_target_property(_aliased "${_t}" ALIASED_TARGET)
      set(_libs "")
      if(_aliased)
        set(_libs "${_aliased}")
      else()
        foreach(_prop LINK_LIBRARIES INTERFACE_LINK_LIBRARIES)
          get_target_property(_l "${_t}" ${_prop})
          if(_l)
            list(APPEND _libs ${_l})
          endif()
        endforeach()
      endif()
      foreach(_l IN LISTS _libs)
        # $<LINK_ONLY:x>, $<BUILD_INTERFACE:x> and similar wrappers -> x; "::@(dir)" markers of
        # links made from another directory are not libraries.
        string(REGEX REPLACE "^\\$<[A-Za-z_]+:(.*)>$" "\\1" _l "${_l}")
        if(_l STREQUAL "" OR _l MATCHES "^::@" OR _l MATCHES "^-" OR _l MATCHES "^\\$<")
          continue()
        endif()
        if(NOT DEFINED _via_${_l})
          set(_via_${_l} "${_t}")
        endif()
        list(APPEND _todo "${_l}")
      endforeach()
    endwhile()
    foreach(_t IN LISTS _seen)
      unset(_via_${_t})
    endforeach()
    string(REPLACE ";" "," _entries "${_entries}")
    string(APPEND _closure "${_core}|${_entries}\n")
  endforeach()
  file(WRITE ${CMAKE_BINARY_DIR}/tests/core_link_closure.txt "${_closure}")
  add_test(NAME core_boundary
    COMMAND ${CMAKE_COMMAND} -DCLOSURE=${CMAKE_BINARY_DIR}/tests/core_link_closure.txt -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/core_boundary.cmake)
endif()

if(MAPLOC_BUILD_TESTS)
  # The six-camera stand-in through the documented mapping-drive -> database -> localization
  # sequence, with the real executable (pano_camera, rig2lcm, placedb build --log, placerec).
  maploc_add_test(rig_placedb_test SOURCES rig_placedb_test.cpp
    DEPS maploc_runtime maploc_camera maploc_placerec maploc_lcmtypes opencv_imgcodecs)
  add_dependencies(rig_placedb_test maploc)
endif()

if(MAPLOC_BUILD_TESTS)
  # `maploc bench load` on the bundled frames: the rig's sizes, the scaled calibration, the whole
  # chain stepping, RESULT's fields; bad options. Runs the real-time chain for a few seconds.
  maploc_add_test(bench_load_test SOURCES bench_load_test.cpp DEPS maploc_runtime maploc_common maploc_lcmtypes)
  add_dependencies(bench_load_test maploc)
endif()
