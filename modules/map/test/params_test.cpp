// MapParams read from YAML through the parameter archive (map tools' ReadMapParamsFile).
#include <fstream>

#include <catch2/catch.hpp>

#include "cli_common.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/params.hpp"

using namespace maploc::map;
using cli_detail::ReadMapParamsFile;

namespace {
std::string TempFile(const std::string& name, const std::string& text) {
  const std::string path = "/tmp/maploc_map_params_test_" + name;
  std::ofstream(path) << text;
  return path;
}
}  // namespace

TEST_CASE("config: unknown keys are errors naming the closest valid one; bad values name file:line", "[map][config]") {
  REQUIRE_THROWS_WITH(ReadMapParamsFile(TempFile("c1.yaml", "raster:\n  resoluton_m: 0.5\n")),
                      Catch::Contains("raster.resoluton_m") && Catch::Contains("resolution_m"));
  REQUIRE_THROWS_WITH(ReadMapParamsFile(TempFile("c2.yaml", "rastr: {}\n")), Catch::Contains("'raster'"));
  REQUIRE_THROWS_WITH(ReadMapParamsFile(TempFile("c3.yaml", "raster:\n  resolution_m: fine\n")),
                      Catch::Contains("c3.yaml:2") && Catch::Contains("a number"));
  REQUIRE_THROWS_WITH(ReadMapParamsFile(TempFile("c4.yaml", "osm:\n  drivable_highways: [primary, highway]\n")),
                      Catch::Contains("'highway' is not an OSM highway"));
  REQUIRE_THROWS_WITH(ReadMapParamsFile(TempFile("c5.yaml", "projection: {kind: mercator}\n")), Catch::Contains("utm"));
  const MapParams ok = ReadMapParamsFile(TempFile("c6.yaml",
      "projection: {kind: utm}\nosm: {drivable_highways: [primary, residential]}\nraster: {resolution_m: 0.25}\n"));
  CHECK(ok.projection.kind == ProjectionKind::kUtm);
  CHECK(ok.osm.drivable_highways.size() == 2);
  CHECK(ok.raster.resolution_m == 0.25);
}

TEST_CASE("config: defaults of every map parameter struct are admissible", "[map][config]") {
  CHECK(maploc::params::Check(MapParams{}).empty());
  CHECK(maploc::params::Check(PathMapParams{}).empty());
  REQUIRE_THROWS_WITH(ReadMapParamsFile(TempFile("c7.yaml", "raster: {margin_m: -1}\n")),
                      Catch::Contains("c7.yaml:1") && Catch::Contains("raster.margin_m") && Catch::Contains("[0, 10000]"));
}
