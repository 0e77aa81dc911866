// map::PathMap -> PathMapData conversion: the association limit of paper B (at most the node's
// feature count) must count the features observable from a node, not only those whose nearest
// node it is.
#include <catch2/catch.hpp>

#include <memory>
#include <vector>

#include "maploc/map/path_map.hpp"
#include "maploc/mcl/pathmap/path_map_adapter.hpp"

using namespace maploc;
using namespace maploc::pathmap;

TEST_CASE("Path-Map nodes own the features within the sensor range", "[pathmap][adapter]") {
  // Straight 100 m route, nodes every 1 m; three features beside x = 50 (5 m left and right,
  // one 10 m ahead of it on the left).
  std::vector<Eigen::Vector2d> track;
  for (int i = 0; i <= 100; ++i) track.emplace_back(i, 0.0);
  map::PathMapParams pp;
  pp.node_spacing_m = 1.0;
  map::PathMap path = map::PathMap::FromTrack(track, pp);
  std::vector<map::MapFeature> features(3);
  features[0].p_map = {50.0, 5.0};
  features[1].p_map = {50.0, -5.0};
  features[2].p_map = {60.0, 5.0};
  path.SetFeatures(features);
  PathIndexParams ip;
  ip.node_feature_radius_m = 30.0;
  const PathMapData data = FromMapPathMap(path);
  REQUIRE(data.features.size() == 3);
  const auto index = std::make_shared<const PathMapIndex>(data, ip);
  const int32_t n = static_cast<int32_t>(path.nodes().size());
  for (int32_t i = 0; i < n; ++i) {
    const Eigen::Vector2d p = path.nodes()[i].p_map;
    int expected = 0;
    for (const auto& f : features) expected += (f.p_map - p).norm() <= 30.0 ? 1 : 0;
    INFO("node " << i << " at x = " << p.x());
    // Nearest-node ownership gave 0 here for all but the 2 nodes at x = 50 and 60.
    REQUIRE(index->NodeFeatureCount(i) == expected);
  }
}
