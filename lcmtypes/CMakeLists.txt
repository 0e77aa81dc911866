# The message set (DESIGN §3): C++ headers for the project, a jar for lcm-spy, Python for tools.
file(GLOB MAPLOC_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)

set(_java_arg)
if(MAPLOC_BUILD_JAVA AND Java_FOUND AND TARGET lcm-java)
  set(_java_arg JAVA_SOURCES maploc_java_sources)
endif()
lcm_wrap_types(
  CPP_HEADERS maploc_cpp_headers CPP11
  ${_java_arg}
  PYTHON_SOURCES maploc_python_sources
  DESTINATION ${CMAKE_BINARY_DIR}/lcmtypes
  ${MAPLOC_LCM_FILES})

lcm_add_library(maploc_lcmtypes CPP ${maploc_cpp_headers})
target_include_directories(maploc_lcmtypes INTERFACE ${CMAKE_BINARY_DIR}/lcmtypes)
target_link_libraries(maploc_lcmtypes INTERFACE lcm)
# LCM 1.5.3's lcm_coretypes.h decodes double/float by writing through int64_t*/int32_t* casts of
# double*/float* (strict-aliasing UB): with g++ 12 -O2 every decoded double came out 0.0. Every
# target that encodes or decodes messages gets -fno-strict-aliasing through this interface.
target_compile_options(maploc_lcmtypes INTERFACE -fno-strict-aliasing)

add_custom_target(maploc_lcmtypes_python ALL DEPENDS ${maploc_python_sources})

if(_java_arg)
  include(UseJava)
  add_jar(maploc_lcmtypes_jar ${maploc_java_sources}
    INCLUDE_JARS lcm-java
    OUTPUT_NAME maploc_lcmtypes
    OUTPUT_DIR ${CMAKE_BINARY_DIR}/share/java)
  get_target_property(MAPLOC_LCM_JAR lcm-java IMPORTED_LOCATION_RELEASE)
  if(NOT MAPLOC_LCM_JAR)
    get_target_property(MAPLOC_LCM_JAR lcm-java JAR_FILE)
  endif()
  set(MAPLOC_LCM_JAR "${MAPLOC_LCM_JAR}" CACHE INTERNAL "")
else()
  message(STATUS "maploc: no JDK found, the lcm-spy jar is not built")
endif()
