// Simulated roadside features (sim_features.hpp): count, offset, spacing and kind statistics
// against the generator's parameters on synthetic road networks, and the CSV round trip through
// map::ReadFeatureCsv.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>

#include "maploc/common/error.hpp"
#include "maploc/map/features.hpp"
#include "maploc/map/projection.hpp"
#include "maploc/map/road_network.hpp"
#include "maploc/sim/sim_features.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc;
using namespace maploc::mcl;

namespace {

constexpr double kLength = 2000.0, kHalfWidth = 3.0;

// A driven straight road along +x (y = 0), an undriven parallel road at y = 500 and an undriven
// crossing road at x = 1000.
map::RoadNetwork TestRoads() {
  map::RoadNetwork::PolylineWay driven, parallel, crossing;
  driven.points_map = {{0.0, 0.0}, {kLength, 0.0}};
  driven.half_width_m = kHalfWidth;
  parallel.points_map = {{0.0, 500.0}, {kLength, 500.0}};
  crossing.points_map = {{1000.0, -300.0}, {1000.0, 300.0}};
  return map::RoadNetwork::FromPolylines({driven, parallel, crossing});
}

// The right lane of the driven road, heading east.
std::vector<Eigen::Vector3d> TestDrive() {
  std::vector<Eigen::Vector3d> d;
  for (double x = 0; x <= kLength; x += 1.0) d.emplace_back(x, -1.5, 0.0);
  return d;
}

}  // namespace

TEST_CASE("sim features follow the spacing offset and kind parameters", "[mcl][simfeatures]") {
  SimFeatureParams p;
  p.spacing_m = 25.0;
  p.spacing_jitter = 0.5;
  p.offset_min_m = 1.0;
  p.offset_max_m = 4.0;
  p.tree_fraction = 0.6;
  p.seed = 7;
  const map::RoadNetwork roads = TestRoads();
  SimFeatureStats st;
  const std::vector<SimFeature> f = GenerateRoadsideFeatures(roads, TestDrive(), p, &st);
  // Only the driven road is used (the crossing one is 90 deg off the drive's heading).
  REQUIRE(st.used_segments == 1);
  REQUIRE(st.used_length_m == Approx(kLength));
  std::map<int, std::vector<double>> along;  // side -> x
  double off_sum = 0;
  int trees = 0;
  for (const auto& x : f) {
    REQUIRE(x.segment == 0);
    // Lateral position = side * (kerb + offset), offset in [min, max].
    REQUIRE(std::abs(x.p_map.y()) - kHalfWidth >= p.offset_min_m - 1e-9);
    REQUIRE(std::abs(x.p_map.y()) - kHalfWidth <= p.offset_max_m + 1e-9);
    REQUIRE((x.p_map.y() > 0) == (x.side > 0));
    off_sum += std::abs(x.p_map.y()) - kHalfWidth;
    trees += x.kind == "natural=tree";
    along[x.side].push_back(x.p_map.x());
    // Dimensions inside the documented ranges.
    if (x.kind == "natural=tree") {
      REQUIRE(x.width_m >= 0.2); REQUIRE(x.width_m <= 0.8); REQUIRE(x.height_m >= 4.0); REQUIRE(x.height_m <= 15.0);
    } else {
      REQUIRE(x.kind == "highway=street_lamp");
      REQUIRE(x.width_m >= 0.1); REQUIRE(x.width_m <= 0.3); REQUIRE(x.height_m >= 3.0); REQUIRE(x.height_m <= 9.0);
    }
  }
  // Candidates per side: a renewal process with mean gap 25 m over 2000 m -> 80 expected; gap
  // coefficient of variation 0.5 / sqrt(3) = 0.29 -> count std sqrt(80) * 0.29 = 2.6: 5 sigma = 13.
  REQUIRE(st.candidates == static_cast<int>(f.size()) + st.dropped_other_road + st.dropped_near_drive);
  // The crossing road (undriven) removes the candidates inside its kerb + offset_min strip
  // (|x - 1000| < 4 m: 8 m of 2000 per side, ~0.3 expected per side), none are near the drive
  // (the lane is 1.5 m from the centre-line, features >= 4 m: 2.5 m > clear_of_drive 2 m).
  REQUIRE(st.dropped_near_drive == 0);
  REQUIRE(st.dropped_other_road <= 3);
  for (int side : {+1, -1}) {
    auto& xs = along[side];
    REQUIRE(std::abs(static_cast<double>(xs.size()) - kLength / p.spacing_m) <= 13.0);
    std::sort(xs.begin(), xs.end());
    double gap_sum = 0;
    int gaps = 0;
    for (size_t i = 1; i < xs.size(); ++i) {
      const double g = xs[i] - xs[i - 1];
      if (xs[i - 1] < 1004.0 && xs[i] > 996.0 && g > p.spacing_m * 1.5 + 1e-9) continue;  // one dropped between
      REQUIRE(g >= p.spacing_m * (1 - p.spacing_jitter) - 1e-9);
      REQUIRE(g <= p.spacing_m * (1 + p.spacing_jitter) + 1e-9);
      gap_sum += g;
      ++gaps;
    }
    // Mean gap: std 25 * 0.29 / sqrt(79) = 0.81 m -> 5 sigma = 4 m.
    REQUIRE(std::abs(gap_sum / gaps - p.spacing_m) < 4.0);
  }
  for (const auto& x : f) {
    // Nothing inside the crossing road's kerb + offset_min, nothing near the undriven parallel road.
    REQUIRE(std::abs(x.p_map.x() - 1000.0) >= 3.0 + p.offset_min_m - 1e-9);
    REQUIRE(std::abs(x.p_map.y()) < 100.0);
  }
  const double n = static_cast<double>(f.size());
  // Offset U(1, 4): mean 2.5, std 3 / sqrt(12) = 0.87 -> 5 sigma of the mean = 0.87 * 5 / sqrt(n).
  REQUIRE(std::abs(off_sum / n - 2.5) < 5 * 0.87 / std::sqrt(n));
  // Trees: binomial(n, 0.6), 5 sigma.
  REQUIRE(std::abs(trees / n - 0.6) < 5 * std::sqrt(0.24 / n));
}

TEST_CASE("sim features keep clear of the driven trajectory and are seeded", "[mcl][simfeatures]") {
  SimFeatureParams p;
  p.offset_min_m = 0.0;
  p.offset_max_m = 1.0;
  p.clear_of_drive_m = 4.5;  // the drive at y = -1.5: right-side features (y in [-4, -3]) are all within 4.5 m
  const map::RoadNetwork roads = TestRoads();
  SimFeatureStats st;
  const auto f = GenerateRoadsideFeatures(roads, TestDrive(), p, &st);
  for (const auto& x : f) REQUIRE(x.side > 0);
  REQUIRE(st.dropped_near_drive > 0);
  // Same seed -> same features; another seed -> different ones.
  const auto g = GenerateRoadsideFeatures(roads, TestDrive(), p);
  REQUIRE(g.size() == f.size());
  for (size_t i = 0; i < f.size(); ++i) REQUIRE(g[i].p_map == f[i].p_map);
  p.seed = 2;
  const auto h = GenerateRoadsideFeatures(roads, TestDrive(), p);
  REQUIRE((h.size() != f.size() || h[0].p_map != f[0].p_map));
  // Bad parameters are rejected with the field name.
  p.offset_min_m = 5.0;
  REQUIRE_THROWS_WITH(GenerateRoadsideFeatures(roads, TestDrive(), p), Catch::Contains("offset"));
  p.offset_min_m = 0.0;
  p.spacing_m = 0.0;
  REQUIRE_THROWS_WITH(GenerateRoadsideFeatures(roads, TestDrive(), p), Catch::Contains("spacing_m"));
}

TEST_CASE("sim feature CSV round trip through ReadFeatureCsv", "[mcl][simfeatures]") {
  map::ProjectionParams pp;
  const map::Projection proj = map::Projection::Create(pp, {49.0, 8.4});  // Karlsruhe
  SimFeatureParams p;
  p.sigma_m = 0.3;
  const auto f = GenerateRoadsideFeatures(TestRoads(), TestDrive(), p);
  REQUIRE(f.size() > 100);
  const std::string csv = std::string(MAPLOC_BINARY_DIR) + "/sim_features_test.csv";
  WriteSimFeatureCsv(csv, f, proj, p, "unit test");
  REQUIRE(FeatureCsvIsSimulated(csv));
  const std::vector<map::MapFeature> r = map::ReadFeatureCsv(csv, proj, 5.0);
  REQUIRE(r.size() == f.size());
  for (size_t i = 0; i < r.size(); ++i) {
    // 1e-9 deg of latitude is 0.1 mm: the round trip is well inside 1 mm.
    REQUIRE((r[i].p_map - f[i].p_map).norm() < 1e-3);
    REQUIRE(r[i].kind == f[i].kind);
    REQUIRE(r[i].cov_m2(0, 0) == Approx(0.09));
    REQUIRE(r[i].cov_m2(1, 1) == Approx(0.09));
    REQUIRE(r[i].cov_m2(0, 1) == Approx(0.0));
  }
  {
    std::ofstream o(csv);
    o << "id,kind,x_m,y_m\n1,natural=tree,0,0\n";
  }
  REQUIRE_FALSE(FeatureCsvIsSimulated(csv));
  REQUIRE_THROWS_WITH(FeatureCsvIsSimulated("/nonexistent.csv"), Catch::Contains("/nonexistent.csv"));
}
