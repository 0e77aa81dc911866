#pragma once
// Options shared by the `maploc map ...` commands and `maploc bench map` (internal header).
#include <string>

#include <CLI/CLI.hpp>

#include "maploc/map/map.hpp"

namespace maploc::map::cli_detail {

struct MapOptions {
  std::string config;      // YAML with MapParams (strict)
  std::string drivable;    // comma-separated highway=* values, overrides the config
  std::string projection;  // local_cartesian | utm, overrides the config
  double resolution_m = 0.0;  // > 0 overrides raster.resolution_m
};

void AddMapOptions(CLI::App* app, MapOptions* o);
MapParams ParamsFrom(const MapOptions& o);
/// MapParams from a YAML file (sections projection, osm, raster) through the parameter archive:
/// unknown keys (closest-key hint), wrong types and out-of-range values throw naming file:line.
MapParams ReadMapParamsFile(const std::string& yaml_path);

/// `<project>/../shared/data/<rel>`
std::string DefaultDataPath(const std::string& rel);

void RegisterRender(CLI::App* map_cmd, int* exit_code);
void RegisterBench(CLI::App* bench_cmd, int* exit_code);

}  // namespace maploc::map::cli_detail
