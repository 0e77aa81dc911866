#include <cmath>
#include <random>

#include <catch2/catch.hpp>

#include "maploc/common/se2.hpp"
#include "maploc/map/road_network.hpp"

using namespace maploc::map;

TEST_CASE("nearest segment equals brute force on random networks, inside and off the map", "[map][road]") {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 10; ++trial) {
    std::uniform_real_distribution<double> u(0.0, 500.0);
    std::vector<RoadNetwork::PolylineWay> ways(2 + trial * 5);
    for (auto& w : ways) {
      Eigen::Vector2d p(u(rng), u(rng));
      for (int i = 0; i < 6; ++i) {
        w.points_map.push_back(p);
        p += Eigen::Vector2d(u(rng) - 250, u(rng) - 250) * 0.2;
      }
      w.oneway = static_cast<Oneway>(rng() % 3);
    }
    const RoadNetwork net = RoadNetwork::FromPolylines(ways);
    std::uniform_real_distribution<double> q(-300.0, 800.0), h(-M_PI, M_PI);
    for (int i = 0; i < 400; ++i) {
      const Eigen::Vector2d p(q(rng), q(rng));
      const double heading = h(rng);
      double best = 1e300, best_metric = 1e300;
      for (const RoadSegment& s : net.segments()) {
        const double d = PointSegmentDistance(p, s.p_a, s.p_b);
        best = std::min(best, d);
        const Oneway ow = net.ways()[s.way].oneway;
        double e = std::abs(maploc::WrapAngle(heading - s.heading_rad));
        const double eb = std::abs(maploc::WrapAngle(heading - s.heading_rad - M_PI));
        if (ow == Oneway::kBackward) e = eb;
        if (ow == Oneway::kNo) e = std::min(e, eb);
        best_metric = std::min(best_metric, std::hypot(d, e * 180 / M_PI));
      }
      REQUIRE(net.NearestSegment(p).distance_m == Approx(best).margin(1e-9));
      REQUIRE(net.NearestSegment(p, heading, HeadingMetric{}).metric == Approx(best_metric).margin(1e-9));
    }
  }
}

TEST_CASE("heading-aware nearest segment picks the carriageway of the right direction", "[map][road]") {
  // Dual carriageway, right-hand traffic: eastbound one-way at y = -4, westbound one-way at y = +4
  // (drawn west -> east with oneway=-1). The query is nearer to the westbound lane.
  RoadNetwork::PolylineWay east{{{0, -4}, {200, -4}}, Oneway::kForward};
  RoadNetwork::PolylineWay west{{{0, 4}, {200, 4}}, Oneway::kBackward};
  const RoadNetwork net = RoadNetwork::FromPolylines({east, west});
  const Eigen::Vector2d p(100, 1.5);
  REQUIRE(net.ways()[net.segments()[net.NearestSegment(p).segment].way].oneway == Oneway::kBackward);
  const SegmentHit eb = net.NearestSegment(p, 0.05, HeadingMetric{});
  CHECK(net.segments()[eb.segment].way == 0);
  CHECK(eb.travel_heading_rad == Approx(0.0).margin(1e-12));
  CHECK(eb.distance_m == Approx(5.5));
  const SegmentHit wb = net.NearestSegment(p, M_PI - 0.05, HeadingMetric{});
  CHECK(net.segments()[wb.segment].way == 1);
  CHECK(std::abs(maploc::WrapAngle(wb.travel_heading_rad - M_PI)) < 1e-12);
  // Ignoring oneway tags both lanes accept both headings: the nearer one wins.
  HeadingMetric any;
  any.respect_oneway = false;
  CHECK(net.segments()[net.NearestSegment(p, 0.05, any).segment].way == 1);
}

TEST_CASE("two-way road: travel heading follows the query direction", "[map][road]") {
  const RoadNetwork net = RoadNetwork::FromPolylines({{{{0, 0}, {100, 100}}}});
  const SegmentHit f = net.NearestSegment({50, 40}, M_PI / 4 + 0.1, HeadingMetric{});
  CHECK(f.travel_heading_rad == Approx(M_PI / 4));
  CHECK(f.heading_error_rad == Approx(0.1));
  const SegmentHit b = net.NearestSegment({50, 40}, -3 * M_PI / 4, HeadingMetric{});
  CHECK(b.travel_heading_rad == Approx(-3 * M_PI / 4));
  CHECK(b.heading_error_rad == Approx(0.0).margin(1e-12));
  CHECK(b.distance_m == Approx(10 / std::sqrt(2.0)));
}

TEST_CASE("network geometry: tangents, lengths, adjacency", "[map][road]") {
  const RoadNetwork net = RoadNetwork::FromPolylines({{{{0, 0}, {3, 4}, {3, 4}, {3, 10}}}});
  REQUIRE(net.segments().size() == 2);  // the duplicate point makes no zero-length segment
  CHECK(net.segments()[0].length_m == Approx(5));
  CHECK(net.segments()[0].tangent.x() == Approx(0.6));
  CHECK(net.segments()[1].heading_rad == Approx(M_PI / 2));
  CHECK(net.TotalLengthM() == Approx(11));
  CHECK(RoadNetwork().NearestSegment({0, 0}).segment == -1);
}
