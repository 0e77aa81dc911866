#include <cmath>
#include <limits>
#include <random>

#include <catch2/catch.hpp>

#include "maploc/common/error.hpp"
#include "maploc/mcl/pathmap/path_map.hpp"
#include "test_features.hpp"

using namespace maploc::pathmap;
using maploc::WrapAngle;
using maploc::MapFeature;
using maploc::pathmap::test::Feature;

namespace {

// L-shaped chain (0,0) -> (10,0) -> (10,10).
PathMapData LPath() {
  PathMapData d;
  d.nodes = {{0, 0, 0, 1}, {10, 0, 0, 2}, {10, 10, M_PI / 2, -1}};
  return d;
}

// Two opposite lanes 3 m apart: A (0,0) -> (100,0) eastbound, B (100,3) -> (0,3) westbound.
PathMapData TwoWay() {
  PathMapData d;
  d.nodes = {{0, 0, 0, 1}, {100, 0, 0, -1}, {100, 3, M_PI, 3}, {0, 3, M_PI, -1}};
  return d;
}

}  // namespace

TEST_CASE("PathMapData validation names the broken element", "[pathmap][map]") {
  std::string err;
  PathMapData d = LPath();
  REQUIRE(d.Validate(&err));
  d.nodes[1].next = 7;
  REQUIRE_FALSE(d.Validate(&err));
  REQUIRE(err.find("node 1") != std::string::npos);
  d = LPath();
  d.nodes[0].x = std::numeric_limits<double>::quiet_NaN();
  REQUIRE_FALSE(d.Validate(&err));
  d = LPath();
  d.features.push_back(Feature(1, 1, Eigen::Matrix2d::Zero(), 0, -1));
  REQUIRE_FALSE(d.Validate(&err));
  REQUIRE(err.find("feature 0") != std::string::npos);
  PathMapData empty;
  empty.nodes = {{0, 0, 0, -1}};
  REQUIRE_THROWS_AS(PathMapIndex(empty, PathIndexParams{}), maploc::Error);
}

TEST_CASE("Nearest segment of an L path by hand", "[pathmap][map]") {
  const PathMapIndex idx(LPath(), PathIndexParams{});
  REQUIRE(idx.num_segments() == 2);
  REQUIRE(idx.total_length_m() == Approx(20.0));
  // Beside the first leg, aligned: foot (5, 0), 2 m.
  PathMatch m = idx.Nearest(5, 2, 0);
  REQUIRE(m.found);
  REQUIRE(m.segment == 0);
  REQUIRE(m.foot_x == Approx(5));
  REQUIRE(m.foot_y == Approx(0).margin(1e-12));
  REQUIRE(m.distance_m == Approx(2));
  REQUIRE(m.metric == Approx(4));
  REQUIRE(m.node == 0);  // foot at 5 m of 10: ties go to the start node
  // (8, 5) heading north: leg 2 is 2 m away with 0 deg, leg 1 is 5 m away with 90 deg.
  m = idx.Nearest(8, 5, M_PI / 2);
  REQUIRE(m.segment == 1);
  REQUIRE(m.distance_m == Approx(2));
  REQUIRE(m.heading_rad == Approx(M_PI / 2));
  // Past the end of a segment the foot point is clamped to the end node.
  m = idx.Nearest(-3, 4, 0);
  REQUIRE(m.segment == 0);
  REQUIRE(m.distance_m == Approx(5));
  REQUIRE(m.node == 0);
  // Arc length: 15 m is half-way up the second leg.
  const maploc::SE2 q = idx.PoseAtArcLength(15.0);
  REQUIRE(q.x == Approx(10));
  REQUIRE(q.y == Approx(5));
  REQUIRE(q.theta == Approx(M_PI / 2));
}

TEST_CASE("Heading-aware match avoids the closer opposite lane", "[pathmap][map]") {
  const PathMapIndex idx(TwoWay(), PathIndexParams{});
  // 0.5 m from the westbound lane, 2.5 m from the eastbound one, heading east:
  // metric eastbound 2.5^2 = 6.25, westbound 0.5^2 + 180^2 (1 m per degree).
  const PathMatch m = idx.Nearest(50, 2.5, 0.0);
  REQUIRE(m.found);
  REQUIRE(m.segment == 0);
  REQUIRE(m.metric == Approx(6.25));
  const PathMatch w = idx.Nearest(50, 2.5, M_PI);
  REQUIRE(w.segment == 1);
  REQUIRE(w.metric == Approx(0.25));
  // Ignoring the heading the westbound lane is the nearest.
  REQUIRE(idx.NearestPosition(50, 2.5).segment == 1);
}

TEST_CASE("No segment in reach and non-finite queries are not found", "[pathmap][map]") {
  PathIndexParams p;
  p.search_radius_m = 20.0;
  const PathMapIndex idx(LPath(), p);
  REQUIRE_FALSE(idx.Nearest(5, 35, 0).found);     // inside the grid, 25.5 m from the corner (10, 10)
  REQUIRE_FALSE(idx.Nearest(5e6, 0, 0).found);    // outside the grid
  REQUIRE_FALSE(idx.Nearest(std::nan(""), 0, 0).found);
  REQUIRE_FALSE(idx.Nearest(5, 1, std::nan("")).found);
  REQUIRE(idx.Nearest(5, 19.5, 0).found);
}

TEST_CASE("Grid nearest segment equals brute force over random queries", "[pathmap][map]") {
  // A random polyline chain plus a second chain: the grid must return the exact argmin of the
  // heading-aware metric among the segments within the search radius.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  PathMapData d;
  double x = 0, y = 0, h = 0;
  for (int i = 0; i < 200; ++i) {
    d.nodes.push_back({x, y, h, i + 1 < 200 ? i + 1 : -1});
    h += 0.3 * u(rng);
    x += 3.0 * std::cos(h);
    y += 3.0 * std::sin(h);
  }
  PathIndexParams p;
  p.search_radius_m = 15.0;
  p.cell_m = 3.0;
  p.simplify_tolerance_m = 0.0;  // exact: one index segment per node pair
  const PathMapIndex idx(d, p);
  std::uniform_real_distribution<double> qx(-50, 650), qa(-M_PI, M_PI);
  int found = 0;
  for (int q = 0; q < 3000; ++q) {
    const double px = 0.5 * (d.nodes[q % 200].x + qx(rng) / 20), py = d.nodes[q % 200].y + u(rng) * 20;
    const double ph = qa(rng);
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i + 1 < 200; ++i) {
      const auto& a = d.nodes[i];
      const auto& b = d.nodes[i + 1];
      const double len = std::hypot(b.x - a.x, b.y - a.y), ux = (b.x - a.x) / len, uy = (b.y - a.y) / len;
      const double t = std::clamp((px - a.x) * ux + (py - a.y) * uy, 0.0, len);
      const double d2 = std::pow(px - a.x - t * ux, 2) + std::pow(py - a.y - t * uy, 2);
      if (d2 > p.search_radius_m * p.search_radius_m) continue;
      const double dh = maploc::WrapAngle(ph - std::atan2(uy, ux)) * 180.0 / M_PI;
      best = std::min(best, d2 + dh * dh);
    }
    const PathMatch m = idx.Nearest(px, py, ph);
    REQUIRE(m.found == std::isfinite(best));
    if (m.found) {
      ++found;
      REQUIRE(m.metric == Approx(best).epsilon(1e-9).margin(1e-9));
    }
  }
  REQUIRE(found > 500);  // the query set does exercise the found branch
}

TEST_CASE("Feature kd-tree k nearest and node feature counts", "[pathmap][map]") {
  PathMapData d = LPath();
  const Eigen::Matrix2d c = Eigen::Matrix2d::Identity() * 0.1;
  d.features = {Feature(1, 1, c, 0, -1), Feature(9, -2, c, 0, -1), Feature(12, 9, c, 0, -1), Feature(30, 30, c, 0, -1)};
  PathIndexParams p;
  p.node_feature_radius_m = 5.0;
  const PathMapIndex idx(d, p);
  int32_t ids[3];
  double d2[3];
  REQUIRE(idx.NearestFeatures(10, 0, 2, ids, d2) == 2);
  REQUIRE(ids[0] == 1);  // (9,-2): 1 + 4 = 5
  REQUIRE(d2[0] == Approx(5));
  REQUIRE(ids[1] == 0);  // (1,1): 81 + 1 = 82, closer than (12,9): 4 + 81 = 85
  REQUIRE(d2[1] == Approx(82));
  // Ownership within 5 m: node (0,0) owns (1,1); node (10,0) owns (9,-2); node (10,10) owns (12,9).
  REQUIRE(idx.NodeFeatureCount(0) == 1);
  REQUIRE(idx.NodeFeatureCount(1) == 1);
  REQUIRE(idx.NodeFeatureCount(2) == 1);
  REQUIRE(idx.NodeFeatureCount(-1) == 0);
  REQUIRE(idx.NearestFeatures(std::nan(""), 0, 2, ids, d2) == 0);
}

TEST_CASE("Collinear runs are merged within the tolerance and nodes stay addressable", "[pathmap][map]") {
  // 200 m straight road resampled at 1 m with 1 cm lateral jitter, then a 90 deg left turn.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> jitter(-0.01, 0.01);
  PathMapData d;
  for (int i = 0; i <= 200; ++i) d.nodes.push_back({double(i), jitter(rng), 0.0, i + 1});
  for (int i = 1; i <= 50; ++i) d.nodes.push_back({200.0, double(i), M_PI / 2, i < 50 ? 201 + i : -1});
  PathIndexParams p;
  const PathMapIndex merged(d, p);
  p.simplify_tolerance_m = 0.0;
  const PathMapIndex exact(d, p);
  REQUIRE(exact.num_segments() == 250);
  // At most 30 m per merged segment: ceil(200 / 30) + ceil(50 / 30) = 7 + 2.
  REQUIRE(merged.num_segments() <= 9);
  REQUIRE(merged.total_length_m() == Approx(exact.total_length_m()).margin(0.01));
  // Every original node lies within the tolerance of its merged chord, so the two polylines are
  // within the tolerance of each other (Hausdorff): position-only distances agree to it, and
  // the node found is the nearest original node to the foot point or its neighbour.
  std::uniform_real_distribution<double> ux(-5, 205), uy(-8, 55);
  for (int q = 0; q < 2000; ++q) {
    const double x = ux(rng), y = uy(rng);
    const PathMatch a = merged.NearestPosition(x, y), b = exact.NearestPosition(x, y);
    if (a.found != b.found) {  // only at the search radius, within the tolerance
      REQUIRE((a.found ? a : b).distance_m > p.search_radius_m - PathIndexParams{}.simplify_tolerance_m);
      continue;
    }
    if (!a.found) continue;
    REQUIRE(std::abs(a.distance_m - b.distance_m) <= PathIndexParams{}.simplify_tolerance_m + 1e-9);
    REQUIRE(std::abs(a.node - b.node) <= 1);
  }
  // Heading-aware along the road: the merged heading is the road direction within 0.02/15 rad.
  const PathMatch m = merged.Nearest(100.0, 1.0, 0.0);
  REQUIRE(m.found);
  REQUIRE(std::abs(m.heading_rad) < 0.01);
  REQUIRE(m.distance_m == Approx(1.0).margin(0.05));
}
