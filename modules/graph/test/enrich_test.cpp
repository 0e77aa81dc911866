#include <catch2/catch.hpp>

#include "maploc/graph/enrich.hpp"

using namespace maploc;
using namespace maploc::graph;

namespace {

MapFeature Feature(int64_t id, double x, double y, double sigma_m) {
  MapFeature f;
  f.id = id;
  f.kind = "natural=tree";
  f.p_map = {x, y};
  f.cov_m2 = Eigen::Matrix2d::Identity() * sigma_m * sigma_m;
  f.width_m = 0.4;
  return f;
}

LandmarkEstimate Landmark(int32_t track, int32_t feature, double x, double y, double sigma_m, int8_t cls = 1) {
  LandmarkEstimate l;
  l.track_id = track;
  l.feature_id = feature;
  l.p_map = {x, y};
  l.cov = Eigen::Matrix2d::Identity() * sigma_m * sigma_m;
  l.class_id = cls;
  return l;
}

}  // namespace

TEST_CASE("EnrichMap updates matched features, keeps the others and adds new landmarks", "[graph][enrich]") {
  EnrichParams p;
  p.min_sigma_m = 0.1;
  const std::vector<MapFeature> given = {Feature(10, 0, 0, 2.0), Feature(11, 50, 0, 2.0)};
  const std::vector<LandmarkEstimate> lms = {
      Landmark(1, 10, 0.5, -0.2, 0.3),       // matched to 10
      Landmark(2, -1, 20, 5, 0.4, 2),        // new pole
      Landmark(3, -1, 30, 5, 3.0),           // too wide (3 m > max_new_sigma_m)
      Landmark(4, -1, 20.3, 5.1, 0.6, 2),    // the pole again under a later track: duplicate
      Landmark(5, -1, 50.5, 0.5, 0.5),       // inside unmatched feature 11's gate: not new
  };
  EnrichSummary s;
  const std::vector<EnrichedFeature> out = EnrichMap(given, lms, p, &s);
  REQUIRE(out.size() == 3);
  CHECK(s.given == 2);
  CHECK(s.matched == 1);
  CHECK(s.added == 1);
  CHECK(s.dropped_wide == 1);
  CHECK(s.dropped_duplicate == 2);
  // Matched: the landmark's position and marginal (which already hold the feature's prior) plus
  // the floor; kind and width stay the map's.
  CHECK(out[0].source == FeatureSource::kMatched);
  CHECK(out[0].feature.p_map == Eigen::Vector2d(0.5, -0.2));
  CHECK(out[0].feature.cov_m2(0, 0) == Approx(0.09 + 0.01));
  CHECK(out[0].feature.cov_m2(0, 1) == 0.0);
  CHECK(out[0].feature.kind == "natural=tree");
  CHECK(out[0].feature.width_m == 0.4);
  CHECK(out[0].track_id == 1);
  CHECK(out[1].source == FeatureSource::kMap);
  CHECK(out[1].feature.p_map == Eigen::Vector2d(50, 0));
  CHECK(out[1].feature.cov_m2(1, 1) == 4.0);
  // New: the better known of the two tracks, an id after the given ones, not surveyed.
  CHECK(out[2].source == FeatureSource::kNew);
  CHECK(out[2].track_id == 2);
  CHECK(out[2].feature.id == 12);
  CHECK(out[2].feature.kind == "landmark=pole");
  CHECK(out[2].feature.class_id == 2);
  CHECK(out[2].feature.cov_m2(0, 0) == Approx(0.16 + 0.01));
  CHECK_FALSE(out[2].feature.cov_known);
  CHECK(out[2].feature.width_m < 0);
  CHECK(std::string(FeatureSourceName(out[2].source)) == "graph");
  CHECK(std::string(FeatureSourceName(out[0].source)) == "map+graph");
}

TEST_CASE("EnrichMap: revisits of one feature keep the best known landmark; invalid ones are counted",
          "[graph][enrich]") {
  EnrichParams p;
  p.min_sigma_m = 0.0;
  const std::vector<MapFeature> given = {Feature(3, 0, 0, 1.0)};
  LandmarkEstimate bad = Landmark(9, -1, 5, 5, 0.2);
  bad.cov(0, 0) = -1.0;
  const std::vector<EnrichedFeature> out =
      EnrichMap(given, {Landmark(1, 3, 0.4, 0, 0.5), Landmark(7, 3, 0.1, 0, 0.2), Landmark(8, 3, 0.3, 0, 0.4), bad}, p);
  REQUIRE(out.size() == 1);
  CHECK(out[0].track_id == 7);
  CHECK(out[0].feature.p_map.x() == 0.1);
  EnrichSummary s;
  EnrichMap({}, {bad}, p, &s);
  CHECK(s.dropped_invalid == 1);
  CHECK(s.added == 0);
}

TEST_CASE("LandmarkAccumulator keeps the newest estimate per track across graph restarts", "[graph][enrich]") {
  LandmarkAccumulator acc;
  acc.Update({Landmark(1, -1, 0, 0, 1.0), Landmark(2, -1, 5, 0, 1.0)});
  acc.Update({Landmark(2, 4, 5.5, 0, 0.3)});  // after a restart only track 2 is in the graph
  const auto all = acc.Landmarks();
  REQUIRE(all.size() == 2);
  CHECK(all[0].track_id == 1);
  CHECK(all[1].p_map.x() == 5.5);
  CHECK(all[1].feature_id == 4);
}
