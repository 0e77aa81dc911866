# modules/map: the digital map. maploc_map = algorithm core (no LCM, no threads): OSM loading,
# projection, road network, distance map, Path-Map, features, binary cache.
# maploc_map_tools = `maploc map compile|info|render|gps-check` and `maploc bench map`.
maploc_add_library(maploc_map
  SOURCES src/projection.cpp src/osm.cpp src/road_network.cpp src/edt.cpp src/distance_map.cpp
          src/features.cpp src/path_map.cpp src/map.cpp src/map_cache.cpp
  DEPS maploc_common Eigen3::Eigen Osmium::Osmium GeographicLib::GeographicLib)

maploc_add_adapter(maploc_map_tools tools SOURCES map_cli.cpp map_render.cpp map_bench.cpp
  DEPS maploc_runtime maploc_map opencv_core opencv_imgproc opencv_imgcodecs)

maploc_add_test(map_test
  SOURCES test/projection_test.cpp test/edt_test.cpp test/road_test.cpp test/path_map_test.cpp
          test/osm_test.cpp test/cache_test.cpp
  DEPS maploc_map)
maploc_add_test(map_params_test SOURCES test/params_test.cpp DEPS maploc_map_tools)
