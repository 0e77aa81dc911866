#include <cmath>
#include <fstream>
#include <random>

#include <catch2/catch.hpp>

#include "maploc/common/error.hpp"
#include "maploc/map/path_map.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc::map;

namespace {
std::string TempFile(const std::string& name, const std::string& text) {
  const std::string path = std::string(MAPLOC_BINARY_DIR) + "/map_test_" + name;
  std::ofstream(path) << text;
  return path;
}
}  // namespace

TEST_CASE("Path-Map nodes are resampled at the spacing with headings", "[map][path]") {
  PathMapParams p;
  p.node_spacing_m = 2.0;
  const PathMap pm = PathMap::FromTrack({{0, 0}, {10, 0}, {10, 10}}, p);
  REQUIRE(pm.nodes().size() == 11);  // 20 m at 2 m: s = 0, 2, ..., 20
  CHECK(pm.LengthM() == Approx(20));
  for (size_t i = 0; i + 1 < pm.nodes().size(); ++i)
    CHECK((pm.nodes()[i + 1].p_map - pm.nodes()[i].p_map).norm() == Approx(2.0));
  CHECK(pm.nodes()[2].heading_rad == Approx(0.0));
  CHECK(pm.nodes()[7].heading_rad == Approx(M_PI / 2));
  REQUIRE_THROWS_AS(PathMap::FromTrack({{1, 1}, {1, 1}}, p), maploc::Error);
}

TEST_CASE("heading-aware nearest path segment picks the leg of the right direction", "[map][path]") {
  // out along y = 0 eastwards, back along y = 3 westwards
  const PathMap pm = PathMap::FromTrack({{0, 0}, {100, 0}, {100, 3}, {0, 3}}, PathMapParams{});
  const PathSegmentHit west = pm.NearestSegment(maploc::SE2(50, 0.5, M_PI));
  CHECK(west.closest_map.y() == Approx(3.0));
  CHECK(west.distance_m == Approx(2.5));
  CHECK(west.signed_offset_m == Approx(2.5));  // south of a westbound leg = its left side
  CHECK(std::abs(west.heading_error_rad) < 1e-9);
  const PathSegmentHit east = pm.NearestSegment(maploc::SE2(50, 2.0, 0.02));
  CHECK(east.closest_map.y() == Approx(0.0).margin(1e-9));
  CHECK(east.s_m == Approx(50.0).margin(1e-9));
  CHECK(pm.NearestSegment(Eigen::Vector2d(50, 2.0)).closest_map.y() == Approx(3.0));  // distance only
}

TEST_CASE("Path-Map heading-aware search equals brute force on random tracks", "[map][path]") {
  std::mt19937 rng(9);
  std::normal_distribution<double> turn(0.0, 0.3);
  std::uniform_real_distribution<double> u(-50, 250), h(-M_PI, M_PI);
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<Eigen::Vector2d> track;
    Eigen::Vector2d p(0, 0);
    double a = 0;
    for (int i = 0; i < 300; ++i) {
      track.push_back(p);
      a += turn(rng);
      p += 1.5 * Eigen::Vector2d(std::cos(a), std::sin(a));
    }
    PathMapParams params;
    params.node_spacing_m = 0.5 + trial;
    params.heading_weight_m_per_deg = 0.2 * (trial + 1);
    const PathMap pm = PathMap::FromTrack(track, params);
    for (int i = 0; i < 300; ++i) {
      const maploc::SE2 q(u(rng) * 0.5, u(rng) * 0.5, h(rng));
      double best = 1e300, best_d = 1e300;
      for (size_t j = 0; j + 1 < pm.nodes().size(); ++j) {
        const double d = PointSegmentDistance(q.translation(), pm.nodes()[j].p_map, pm.nodes()[j + 1].p_map);
        const double e = std::abs(maploc::WrapAngle(q.theta - pm.nodes()[j].heading_rad)) * 180 / M_PI;
        best = std::min(best, std::hypot(d, params.heading_weight_m_per_deg * e));
        best_d = std::min(best_d, d);
      }
      REQUIRE(pm.NearestSegment(q).metric == Approx(best).margin(1e-9));
      REQUIRE(pm.NearestSegment(q.translation()).distance_m == Approx(best_d).margin(1e-9));
    }
  }
}

TEST_CASE("Path-Map route follows oneway streets through the road graph", "[map][path]") {
  // A 100 m square block; its south edge (0,0)-(100,0) is one-way westwards (drawn eastwards with
  // oneway=-1), so east-bound traffic goes around the block (300 m), west-bound takes 100 m.
  const RoadNetwork net = RoadNetwork::FromPolylines(
      {{{{0, 0}, {100, 0}}, Oneway::kBackward}, {{{0, 0}, {0, 100}, {100, 100}, {100, 0}}, Oneway::kNo}});
  REQUIRE(net.nodes().size() == 4);  // shared corners are one node
  CHECK(PathMap::FromRoute(net, {0, 0}, {100, 0}, PathMapParams{}, true).LengthM() == Approx(300.0));
  CHECK(PathMap::FromRoute(net, {0, 0}, {100, 0}, PathMapParams{}, false).LengthM() == Approx(100.0));
  const PathMap back = PathMap::FromRoute(net, {100, 0}, {0, 0}, PathMapParams{}, true);
  CHECK(back.LengthM() == Approx(100.0));
  CHECK(back.nodes()[10].heading_rad == Approx(M_PI));
  const RoadNetwork split = RoadNetwork::FromPolylines({{{{0, 0}, {10, 0}}}, {{{50, 0}, {60, 0}}}});
  REQUIRE_THROWS_WITH(PathMap::FromRoute(split, {0, 0}, {60, 0}, PathMapParams{}), Catch::Contains("not reachable"));
}

TEST_CASE("features: radius search equals brute force and attach to path nodes", "[map][path][features]") {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(0, 200);
  std::vector<MapFeature> f(300);
  for (size_t i = 0; i < f.size(); ++i) {
    f[i].id = static_cast<int64_t>(i);
    f[i].p_map = {u(rng), u(rng)};
  }
  const FeatureIndex index(f);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector2d q(u(rng), u(rng));
    const auto hits = index.WithinRadius(q, 25.0);
    size_t brute = 0;
    for (const auto& g : f) brute += (g.p_map - q).norm() <= 25.0;
    REQUIRE(hits.size() == brute);
    for (size_t k = 1; k < hits.size(); ++k) REQUIRE(hits[k - 1].distance_m <= hits[k].distance_m);
    double nearest = 1e300;
    for (const auto& g : f) nearest = std::min(nearest, (g.p_map - q).norm());
    REQUIRE(index.Nearest(q).distance_m == Approx(nearest));
  }
  PathMapParams pp;
  pp.feature_attach_radius_m = 10;
  PathMap pm = PathMap::FromTrack({{0, 100}, {200, 100}}, pp);
  pm.SetFeatures(f);
  int attached = 0;
  for (const MapFeature& g : pm.features().features()) {
    if (g.path_node < 0) {
      REQUIRE(std::abs(g.p_map.y() - 100) > 9.99);
      continue;
    }
    ++attached;
    REQUIRE((pm.nodes()[g.path_node].p_map - g.p_map).norm() <= 10.0);
    REQUIRE(std::abs(pm.nodes()[g.path_node].p_map.x() - g.p_map.x()) <= 0.5 + 1e-9);  // nearest of 1 m spaced nodes
  }
  CHECK(attached > 0);
}

TEST_CASE("track and feature CSV readers give clear errors", "[map][path][io]") {
  REQUIRE_THROWS_WITH(ReadTrackCsv(TempFile("t1.csv", "a,b\n1,2\n")), Catch::Contains("lat_deg"));
  REQUIRE_THROWS_WITH(ReadTrackCsv(TempFile("t2.csv", "lat_deg,lon_deg\n49,x\n")), Catch::Contains("line 2"));
  REQUIRE_THROWS_WITH(ReadTrackCsv(TempFile("t3.csv", "lat_deg,lon_deg\n95,8\n")), Catch::Contains("out of range"));
  REQUIRE(ReadTrackKml(TempFile("t.kml", "<kml><coordinates>8.1,49.2,100 8.2,49.3,101</coordinates></kml>")).size() == 2);
  REQUIRE_THROWS_WITH(ReadTrackKml(TempFile("t2.kml", "<kml></kml>")), Catch::Contains("coordinates"));
  const Projection proj;
  const auto ok = ReadFeatureCsv(TempFile("f.csv", "id,kind,x_m,y_m,sxx_m2,sxy_m2,syy_m2\n1,pole,3,4,1,0.5,2\n"), proj, 1.0);
  REQUIRE(ok.size() == 1);
  CHECK(ok[0].cov_m2(0, 1) == 0.5);
  REQUIRE_THROWS_WITH(ReadFeatureCsv(TempFile("f2.csv", "id,kind,x_m,y_m,sxx_m2,sxy_m2,syy_m2\n1,pole,3,4,1,2,1\n"), proj, 1.0),
                      Catch::Contains("positive definite"));
  REQUIRE_THROWS_WITH(ReadFeatureCsv(TempFile("f3.csv", "id,kind\n1,pole\n"), proj, 1.0), Catch::Contains("x_m,y_m"));
}
