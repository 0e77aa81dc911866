# modules/map: the digital map (issue 5). maploc_map = algorithm core (no LCM, no threads):
# OSM loading, projection, road network, distance map, Path-Map, features, cache.
# maploc_map_cli = `maploc map compile|info|render|gps-check` and `maploc bench map`.
maploc_add_library(maploc_map
  SOURCES src/projection.cpp src/osm.cpp src/road_network.cpp src/edt.cpp src/distance_map.cpp
          src/features.cpp src/map.cpp
  DEPS maploc_common Eigen3::Eigen Osmium::Osmium GeographicLib::GeographicLib)
target_include_directories(maploc_map PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)

add_library(maploc_map_cli STATIC src/map_cli.cpp)
target_link_libraries(maploc_map_cli PUBLIC maploc_runtime maploc_map)
