#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include "maploc/common/error.hpp"
#include "maploc/map/map.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc::map;

namespace {
const std::string kKitti06 = std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06/kitti_06.osm";
}

TEST_CASE("map cache round trip reproduces the compiled map", "[map][cache]") {
  MapParams params;
  params.raster.resolution_m = 1.0;
  const Map a = Map::Compile(kKitti06, params);
  const std::string path = std::string(MAPLOC_BINARY_DIR) + "/map_test_cache.maploc-map";
  a.Save(path);
  const Map b = Map::LoadCache(path);
  REQUIRE(b.roads().segments().size() == a.roads().segments().size());
  REQUIRE(b.distance().distances_m() == a.distance().distances_m());
  REQUIRE(b.distance().segment_ids() == a.distance().segment_ids());
  REQUIRE(b.features().size() == a.features().size());
  CHECK(b.params().Hash() == a.params().Hash());
  CHECK(b.source_key() == a.source_key());
  const LatLon ll{49.0535, 8.3972};
  CHECK((b.projection().Forward(ll) - a.projection().Forward(ll)).norm() < 1e-9);
  const Eigen::Vector2d p = a.projection().Forward(ll);
  CHECK(b.roads().NearestSegment(p).distance_m == a.roads().NearestSegment(p).distance_m);
}

TEST_CASE("LoadOrCompile hits the cache and keys it by the parameters", "[map][cache]") {
  const std::string dir = std::string(MAPLOC_BINARY_DIR) + "/map_test_cache_dir";
  std::filesystem::remove_all(dir);
  MapParams params;
  params.raster.resolution_m = 2.0;
  const Map first = Map::LoadOrCompile(kKitti06, params, dir);
  CHECK_FALSE(first.stats().from_cache);
  const Map second = Map::LoadOrCompile(kKitti06, params, dir);
  CHECK(second.stats().from_cache);
  params.raster.resolution_m = 1.0;
  CHECK(Map::CacheKey(kKitti06, params) != first.source_key());
  CHECK_FALSE(Map::LoadOrCompile(kKitti06, params, dir).stats().from_cache);
}

TEST_CASE("a corrupt or foreign cache file is a clear error", "[map][cache][errors]") {
  MapParams params;
  params.raster.resolution_m = 2.0;
  const std::string path = std::string(MAPLOC_BINARY_DIR) + "/map_test_trunc.maploc-map";
  Map::Compile(kKitti06, params).Save(path);
  std::filesystem::resize_file(path, std::filesystem::file_size(path) / 2);
  REQUIRE_THROWS_WITH(Map::LoadCache(path), Catch::Contains("truncated") || Catch::Contains("corrupt"));
  std::ofstream(path) << "hello world, definitely not a map";
  REQUIRE_THROWS_WITH(Map::LoadCache(path), Catch::Contains("not a maploc map cache"));
}

TEST_CASE("writers compiling the same cache entry at once all succeed", "[map][cache]") {
  // A sweep runs its evaluations in parallel on a fresh cache: each compiles the same entry and
  // moves it into place. Four threads at once; every one returns the map, and the entry left is
  // whole (a later load hits it).
  const std::string dir = std::string(MAPLOC_BINARY_DIR) + "/map_test_cache_race";
  std::filesystem::remove_all(dir);
  MapParams params;
  params.raster.resolution_m = 2.0;
  std::vector<std::thread> threads;
  std::vector<std::string> errors(4);
  std::vector<size_t> segments(4, 0);
  for (int k = 0; k < 4; ++k)
    threads.emplace_back([&, k] {
      try {
        segments[k] = Map::LoadOrCompile(kKitti06, params, dir).roads().segments().size();
      } catch (const maploc::Error& e) {
        errors[k] = e.what();
      }
    });
  for (std::thread& t : threads) t.join();
  for (int k = 0; k < 4; ++k) {
    INFO("writer " << k << ": " << errors[k]);
    CHECK(errors[k].empty());
    CHECK(segments[k] > 0);
  }
  const Map again = Map::LoadOrCompile(kKitti06, params, dir);
  CHECK(again.stats().from_cache);
  CHECK(again.roads().segments().size() == segments[0]);
  size_t left = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    INFO(e.path().filename().string());
    CHECK(e.path().extension() == ".maploc-map");  // no temporary left behind
    ++left;
  }
  CHECK(left == 1);
}
