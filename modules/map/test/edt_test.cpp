#include <cmath>
#include <random>

#include <catch2/catch.hpp>

#include "maploc/common/se2.hpp"
#include "maploc/map/distance_map.hpp"
#include "maploc/map/edt.hpp"

using namespace maploc::map;

namespace {

double BruteRoadDistance(const RoadNetwork& net, const Eigen::Vector2d& p) {
  double best = 1e300;
  for (const RoadSegment& s : net.segments()) best = std::min(best, PointSegmentDistance(p, s.p_a, s.p_b));
  return best;
}

RoadNetwork RandomNetwork(std::mt19937* rng, int ways, double extent_m) {
  std::uniform_real_distribution<double> u(0.0, extent_m);
  std::vector<RoadNetwork::PolylineWay> w(ways);
  for (auto& way : w) {
    const int n = 2 + static_cast<int>((*rng)() % 4);
    for (int i = 0; i < n; ++i) way.points_map.push_back({u(*rng), u(*rng)});
  }
  return RoadNetwork::FromPolylines(w);
}

}  // namespace

TEST_CASE("exact EDT equals brute force on random binary images", "[map][edt]") {
  std::mt19937 rng(42);
  for (int trial = 0; trial < 60; ++trial) {
    const int w = 1 + static_cast<int>(rng() % 70), h = 1 + static_cast<int>(rng() % 70);
    const double density = trial % 3 == 0 ? 0.002 : (trial % 3 == 1 ? 0.05 : 0.4);
    std::vector<uint8_t> seeds(static_cast<size_t>(w) * h);
    std::bernoulli_distribution b(density);
    for (auto& s : seeds) s = b(rng);
    std::vector<float> d2;
    std::vector<int32_t> nearest;
    SquaredEdt(seeds, w, h, &d2, &nearest);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        long best = -1;
        for (int sy = 0; sy < h; ++sy)
          for (int sx = 0; sx < w; ++sx)
            if (seeds[sy * w + sx]) {
              const long d = long(sx - x) * (sx - x) + long(sy - y) * (sy - y);
              if (best < 0 || d < best) best = d;
            }
        const size_t c = static_cast<size_t>(y) * w + x;
        if (best < 0) {
          REQUIRE(std::isinf(d2[c]));
          REQUIRE(nearest[c] == -1);
          continue;
        }
        REQUIRE(d2[c] == static_cast<float>(best));  // integers < 2^24: exact in float
        const int nx = nearest[c] % w, ny = nearest[c] / w;
        REQUIRE(seeds[nearest[c]]);
        REQUIRE(long(nx - x) * (nx - x) + long(ny - y) * (ny - y) == best);  // ties: any nearest seed
      }
  }
}

TEST_CASE("distance map is exact for a single straight road", "[map][edt]") {
  const RoadNetwork net = RoadNetwork::FromPolylines({{{{-50.3, 10.2}, {80.1, 37.7}}}});
  RasterParams rp;
  rp.resolution_m = 0.5;
  rp.margin_m = 20;
  const DistanceMap dm = DistanceMap::Build(net, rp);
  for (int iy = 0; iy < dm.height(); iy += 3)
    for (int ix = 0; ix < dm.width(); ix += 3) {
      const Eigen::Vector2d c = dm.CellCentre(ix, iy);
      // one segment: the corrected distance is the exact point-segment distance (float rounding)
      REQUIRE(dm.CellDistance(ix, iy) == Approx(BruteRoadDistance(net, c)).margin(1e-4));
      REQUIRE(dm.CellSegment(ix, iy) == 0);
    }
}

TEST_CASE("distance map agrees with brute force on random road maps within the raster bound", "[map][edt]") {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 6; ++trial) {
    const double res = trial % 2 ? 0.5 : 1.0;
    const RoadNetwork net = RandomNetwork(&rng, 3 + trial * 3, 150.0);
    RasterParams rp;
    rp.resolution_m = res;
    rp.margin_m = 15;
    const DistanceMap dm = DistanceMap::Build(net, rp);
    // At a cell centre the value is the distance to the segment of the nearest seed: never below
    // the true distance, and above it by at most res (1/4 + sqrt 2) (sample spacing res/2,
    // seed-centre offset <= res/sqrt 2 twice).
    const double cell_bound = res * (0.25 + std::sqrt(2.0)) + 1e-4;
    for (int iy = 0; iy < dm.height(); iy += 2)
      for (int ix = 0; ix < dm.width(); ix += 2) {
        const double exact = BruteRoadDistance(net, dm.CellCentre(ix, iy));
        const double e = dm.CellDistance(ix, iy) - exact;
        REQUIRE(e >= -1e-4);
        REQUIRE(e <= cell_bound);
      }
    // Bilinear values of a 1-Lipschitz function add at most res / sqrt 2.
    const Eigen::Vector2d lo = dm.origin_map(), hi = dm.CellCentre(dm.width() - 1, dm.height() - 1);
    std::uniform_real_distribution<double> ux(lo.x(), hi.x()), uy(lo.y(), hi.y());
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector2d p(ux(rng), uy(rng));
      const double e = dm.Distance(p.x(), p.y()) - BruteRoadDistance(net, p);
      REQUIRE(e >= -res / std::sqrt(2.0) - 1e-4);
      REQUIRE(e <= cell_bound + res / std::sqrt(2.0));
    }
  }
}

TEST_CASE("distance gradient equals central differences inside cells", "[map][edt]") {
  std::mt19937 rng(5);
  const RoadNetwork net = RandomNetwork(&rng, 6, 100.0);
  RasterParams rp;
  rp.resolution_m = 0.5;
  const DistanceMap dm = DistanceMap::Build(net, rp);
  std::uniform_real_distribution<double> u(0.0, 100.0), f(0.1, 0.9);
  for (int i = 0; i < 500; ++i) {
    // a point well inside a cell, so p +- h stays in the same bilinear patch
    const Eigen::Vector2d o = dm.origin_map();
    const double x = o.x() + (std::floor((u(rng) - o.x()) / 0.5) + f(rng)) * 0.5;
    const double y = o.y() + (std::floor((u(rng) - o.y()) / 0.5) + f(rng)) * 0.5;
    float gx, gy;
    dm.Distance(x, y, &gx, &gy);
    const double h = 1e-2;
    const double nx = (dm.Distance(x + h, y) - dm.Distance(x - h, y)) / (2 * h);
    const double ny = (dm.Distance(x, y + h) - dm.Distance(x, y - h)) / (2 * h);
    REQUIRE(gx == Approx(nx).margin(2e-2));  // float values of ~100 m: difference quotient noise
    REQUIRE(gy == Approx(ny).margin(2e-2));
  }
}

TEST_CASE("distance outside the grid is continuous and an upper bound", "[map][edt]") {
  const RoadNetwork net = RoadNetwork::FromPolylines({{{{0, 0}, {100, 0}}}});
  RasterParams rp;
  rp.margin_m = 10;
  const DistanceMap dm = DistanceMap::Build(net, rp);
  for (double y : {30.0, 200.0, -500.0}) {
    const double exact = BruteRoadDistance(net, {50, y});
    CHECK(dm.Distance(50, y) >= exact - 1e-3);
    CHECK(dm.Distance(50, y) == Approx(exact).margin(0.5));  // straight road: border value exact
  }
  CHECK(dm.Distance(300, 0) == Approx(200).margin(0.5));
  CHECK(std::isinf(dm.Distance(NAN, 0)));
}

TEST_CASE("road tangent along a straight and a curved road", "[map][edt][tangent]") {
  // straight road at 30 deg
  const double a = 30 * M_PI / 180;
  const RoadNetwork straight = RoadNetwork::FromPolylines({{{{0, 0}, {200 * std::cos(a), 200 * std::sin(a)}}}});
  RasterParams rp;
  const DistanceMap ds = DistanceMap::Build(straight, rp);
  for (double s = 10; s < 190; s += 7)
    for (double off : {-8.0, 0.0, 5.0}) {
      const Eigen::Vector2d p = s * Eigen::Vector2d(std::cos(a), std::sin(a)) + off * Eigen::Vector2d(-std::sin(a), std::cos(a));
      REQUIRE(ds.TangentHeadingAt(p.x(), p.y()) == Approx(a).margin(1e-6));
    }
  // circle of radius 100 m as a polyline with 1 degree steps, counter-clockwise
  RoadNetwork::PolylineWay circle;
  for (int k = 0; k <= 360; ++k)
    circle.points_map.push_back(100.0 * Eigen::Vector2d(std::cos(k * M_PI / 180), std::sin(k * M_PI / 180)));
  const RoadNetwork curved = RoadNetwork::FromPolylines({circle});
  const DistanceMap dc = DistanceMap::Build(curved, rp);
  for (double phi = 0.3; phi < 360; phi += 4.1)
    for (double r : {92.0, 100.0, 106.0}) {
      const double t = phi * M_PI / 180;
      const float h = dc.TangentHeadingAt(r * std::cos(t), r * std::sin(t));
      // the chord of a 1-degree step is off the true tangent by <= 0.5 deg; the nearest-seed
      // segment may be the neighbour: <= 1.5 deg in total
      REQUIRE(std::abs(maploc::WrapAngle(h - (t + M_PI / 2))) * 180 / M_PI <= 1.5);
    }
}

TEST_CASE("distance map refuses an oversized grid with a clear error", "[map][edt]") {
  const RoadNetwork net = RoadNetwork::FromPolylines({{{{0, 0}, {100000, 100000}}}});
  RasterParams rp;
  rp.resolution_m = 0.5;
  REQUIRE_THROWS_WITH(DistanceMap::Build(net, rp), Catch::Contains("max_cells"));
  REQUIRE_THROWS_WITH(DistanceMap::Build(RoadNetwork{}, rp), Catch::Contains("no segments"));
}
