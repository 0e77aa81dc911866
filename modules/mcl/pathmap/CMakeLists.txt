# modules/mcl/pathmap: Path-Map MCL of paper B (Burger et al. IROS 2019). maploc_mcl_pathmap is
# the core (no LCM, no threads): Path-Map index, measurement model, filter, synthetic worlds, the
# LocalizationFilter wrapper and the "pathmap" factory (map module adapter).
maploc_add_library(maploc_mcl_pathmap
  SOURCES src/path_map.cpp src/measurement.cpp src/pathmap_mcl.cpp src/synthetic.cpp
          src/pathmap_filter.cpp src/pathmap_window_filter.cpp src/path_map_adapter.cpp src/pathmap_factory.cpp
  DEPS maploc_common maploc_mcl maploc_map Eigen3::Eigen)
maploc_add_test(mcl_pathmap_test
  SOURCES test/path_map_test.cpp test/measurement_test.cpp test/pathmap_mcl_test.cpp
          test/pathmap_filter_test.cpp test/adapter_test.cpp
  DEPS maploc_mcl_pathmap maploc_runtime)

# `maploc bench pathmap` (linked into maploc through maploc_mcl_tools).
maploc_add_adapter(maploc_mcl_pathmap_tools tools SOURCES pathmap_cli.cpp DEPS maploc_runtime maploc_mcl_pathmap)
