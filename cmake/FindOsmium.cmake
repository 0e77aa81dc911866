# libosmium is header-only; its readers need expat (XML), zlib and bz2 (compressed files) and
# protozero (PBF, header-only). Defines Osmium::Osmium.
find_path(OSMIUM_INCLUDE_DIR osmium/osm.hpp)
find_path(PROTOZERO_INCLUDE_DIR protozero/pbf_reader.hpp)
find_package(EXPAT REQUIRED)
find_package(ZLIB REQUIRED)
find_package(BZip2 REQUIRED)
find_package(Threads REQUIRED)
find_library(LZ4_LIBRARY lz4)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(Osmium REQUIRED_VARS OSMIUM_INCLUDE_DIR PROTOZERO_INCLUDE_DIR)
if(Osmium_FOUND AND NOT TARGET Osmium::Osmium)
  add_library(Osmium::Osmium INTERFACE IMPORTED)
  set(_libs EXPAT::EXPAT ZLIB::ZLIB BZip2::BZip2 Threads::Threads)
  if(LZ4_LIBRARY)
    list(APPEND _libs ${LZ4_LIBRARY})
  endif()
  set_target_properties(Osmium::Osmium PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${OSMIUM_INCLUDE_DIR};${PROTOZERO_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES "${_libs}")
endif()
