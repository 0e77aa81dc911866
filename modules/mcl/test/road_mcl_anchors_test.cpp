// Long-lived place anchors (road_mcl_anchors.cpp): an anchor that left the trajectory window is
// still scored, with the along-chord sigma of the VO drift model, and forgotten once its sigma
// passes far_anchor_max_sigma_m. On a straight road the window alone cannot tell two positions
// along the road apart, so the weight ratio of a particle shifted along it measures the kept
// anchor's term exactly; the expected values come from the sigma model in road_mcl.hpp.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include "maploc/mcl/road_mcl.hpp"
#include "straight_road.hpp"

using namespace maploc;
using namespace maploc::mcl;

namespace {

// A straight east-west road y = 0, 1.2 km long (straight_road.hpp).
OwnedRoadField StraightRoad() { return test::StraightRoadField(2400); }

// Initialises from an exact place match at the origin (the one anchor), drives `metres` east at
// 1 m per step with exact stereo VO and no further matches, then weighs two particles on the
// true pose and `shift_m` ahead of it along the road: returns w(ahead) / w(true).
double WeightRatioAfter(const RoadMclParams& p, int metres, double shift_m) {
  OwnedRoadField road = StraightRoad();
  RoadMcl mcl(p, road.field);
  FilterInput first;
  first.has_place = true;
  first.place.node_id = 1;
  first.place.probability = 0.9;
  first.place.confident = true;
  first.place.on_road = true;
  mcl.Update(first);
  for (int i = 1; i <= metres; ++i) {
    FilterInput in;
    in.utime = i * 100000;
    in.has_vo = true;
    in.vo.utime = in.utime;
    in.vo.dx = 1.0;
    mcl.Update(in);
  }
  const float x = static_cast<float>(metres);
  mcl.SetParticles({{x, 0.f, 0.f, 1.f, 0.5f}, {x + static_cast<float>(shift_m), 0.f, 0.f, 1.f, 0.5f}});
  mcl.MeasurementUpdate();
  return mcl.weights()[1] / mcl.weights()[0];
}

// The kept anchor's term for an along-chord error e, D metres beyond the window (road_mcl.hpp:
// place_sigma^2 + 2 sigma_s^2 c_s^2 (D / c_s - 1 + exp(-D / c_s))), relative to e = 0.
double ExpectedRatio(const RoadMclParams& p, double beyond_m, double e) {
  const double cs = p.far_anchor_scale_corr_m, ss = p.far_anchor_scale_std, x = beyond_m / cs;
  const double var = p.place_sigma_m * p.place_sigma_m + 2.0 * ss * ss * cs * cs * (x - 1.0 + std::exp(-x));
  const double f = p.place_outlier_floor;
  return (std::exp(-e * e / (2.0 * var)) + f) / (1.0 + f);
}

}  // namespace

TEST_CASE("a place anchor that left the window still holds the along-track position", "[mcl][anchors]") {
  RoadMclParams p;
  p.num_particles = 200;
  p.seed = 3;
  p.far_anchors = 8;  // heading-rate bias on (default): the weighed particles carry beta = 0
  p.place_evidence_once = false;  // the kept anchors weigh the cloud with the window's anchors
  const double shift_m = 6.0;
  // 150 m: the anchor at the start is 50 m beyond the 100 m window (the travel is measured with
  // the cloud's scale, 1 +- 1 %, and the sigma table steps by 5 m: 45-55 m).
  const double ratio = WeightRatioAfter(p, 150, shift_m);
  const double lo = std::min(ExpectedRatio(p, 45.0, shift_m), ExpectedRatio(p, 55.0, shift_m));
  const double hi = std::max(ExpectedRatio(p, 45.0, shift_m), ExpectedRatio(p, 55.0, shift_m));
  INFO("w(6 m ahead) / w(true) = " << ratio << ", expected " << lo << " .. " << hi);
  CHECK(ratio >= lo - 1e-3);
  CHECK(ratio <= hi + 1e-3);

  // Far beyond the window the across-chord sigma passes far_anchor_max_sigma_m (10 m at ~300 m
  // beyond it with the default heading-rate bias model, road_mcl.hpp): the anchor is forgotten and the straight road cannot tell the two
  // particles apart.
  CHECK(WeightRatioAfter(p, 520, shift_m) == Approx(1.0).epsilon(1e-6));

  // Without the kept anchors the same drive cannot tell them apart at 150 m either.
  RoadMclParams off = p;
  off.far_anchors = 0;
  CHECK(WeightRatioAfter(off, 150, shift_m) == Approx(1.0).epsilon(1e-6));
}

namespace {

// Along-track std of the cloud's mode [m] 28 m after one exact match at x = 12 m: 2000 particles
// spread evenly over x in [-20, 20] m on the straight road, exact VO east, 1 m per step.
double AlongStdAfterOneMatch(const RoadMclParams& p) {
  OwnedRoadField road = StraightRoad();
  RoadMcl mcl(p, road.field);
  std::vector<ParticlePose> cloud;
  for (int k = 0; k < 2000; ++k) cloud.push_back({-20.f + 40.f * (k + 0.5f) / 2000.f, 0.f, 0.f, 1.f, 1.f / 2000.f});
  mcl.SetParticles(cloud);
  FilterOutput out;
  for (int i = 1; i <= 40; ++i) {
    FilterInput in;
    in.utime = i * 100000;
    in.has_vo = true;
    in.vo.utime = in.utime;
    in.vo.dx = 1.0;
    if (i == 12) {
      in.has_place = true;
      in.place.node_id = 1;
      in.place.x = 12.0;
      in.place.probability = 0.9;
      in.place.confident = true;
      in.place.on_road = true;
    }
    out = mcl.Update(in);
  }
  return std::sqrt(out.cov(0, 0));
}

}  // namespace

TEST_CASE("place evidence weighed once counts a match once", "[mcl][anchors]") {
  // Weighed once, the match turns the even prior over +-20 m into prior x (exp(-d^2 / 2 sp^2) + f):
  // within the mode's 10 m radius a Gaussian of sp = 3 m (mass sqrt(2 pi) 3 = 7.5) on a floor of
  // f = 0.05 (mass 1 over +-10 m, variance 33.3 m^2): variance (7.5 x 9 + 33.3) / 8.5 = 11.9 m^2,
  // std 3.4 m, widened by 28 m of prediction noise (< 0.6 m). Scored at every window update the
  // same match re-selects the cloud at each resample and the std shrinks far below sp.
  RoadMclParams p;
  p.num_particles = 2000;
  p.seed = 5;
  p.place_inject_fraction = 0.0;  // no copies moved onto the match: the evidence alone
  p.place_evidence_once = true;
  const double sd = AlongStdAfterOneMatch(p);
  INFO("along-track std of the mode 28 m after the match: " << sd << " m");
  CHECK(sd > 0.8 * 3.4);
  CHECK(sd < 1.2 * (3.4 + 0.6));
}

TEST_CASE("a place match the cloud does not see stays a window anchor", "[mcl][anchors]") {
  // A cloud 30 m behind the vehicle (exact VO east, 1 m per step) gets a match at the vehicle:
  // every particle is 28-32 m from it, far beyond sigma sqrt(2 ln(1 / f)) = 7.3 m, so weighed once
  // it would give each one the floor. Kept as a window anchor, it still scores whatever particles
  // reach it: two set on the match and 5 m beyond it weigh exp(-5^2 / (2 sigma^2)) + f against
  // 1 + f (the road is straight: their chamfer costs are equal). Weighed once, the anchor scores
  // only the hypotheses and the ratio is 1.
  auto ratio = [](bool unseen_as_anchor) {
    OwnedRoadField road = StraightRoad();
    RoadMclParams p;
    p.num_particles = 200;
    p.seed = 4;
    p.place_evidence_once = true;
    p.place_once_unseen_as_anchor = unseen_as_anchor;
    RoadMcl mcl(p, road.field);
    std::vector<ParticlePose> cloud;
    for (int k = 0; k < 200; ++k) cloud.push_back({-32.f + 4.f * (k + 0.5f) / 200.f, 0.f, 0.f, 1.f, 1.f / 200.f});
    mcl.SetParticles(cloud);
    for (int i = 1; i <= 20; ++i) {
      FilterInput in;
      in.utime = i * 100000;
      in.has_vo = true;
      in.vo.utime = in.utime;
      in.vo.dx = 1.0;
      if (i == 20) {
        in.has_place = true;
        in.place.node_id = 7;
        in.place.x = 20.0;
        in.place.probability = 0.9;
        in.place.confident = true;
        in.place.on_road = true;
      }
      mcl.Update(in);
    }
    mcl.SetParticles({{20.f, 0.f, 0.f, 1.f, 0.5f}, {25.f, 0.f, 0.f, 1.f, 0.5f}});
    mcl.MeasurementUpdate();
    return mcl.weights()[1] / mcl.weights()[0];
  };
  const RoadMclParams d;
  const double f = d.place_outlier_floor, sp = d.place_sigma_m;
  const double expected = (std::exp(-25.0 / (2.0 * sp * sp)) + f) / (1.0 + f);
  CHECK(ratio(true) == Approx(expected).epsilon(1e-3));
  CHECK(ratio(false) == Approx(1.0).epsilon(1e-6));
}

TEST_CASE("long-lived anchor parameters are validated", "[mcl][anchors]") {
  OwnedRoadField road = StraightRoad();
  RoadMclParams p;
  p.far_anchors = -1;
  REQUIRE_THROWS_WITH(RoadMcl(p, road.field), Catch::Contains("far_anchors"));
  p = RoadMclParams();
  p.far_anchor_max_sigma_m = 0.0;
  REQUIRE_THROWS_WITH(RoadMcl(p, road.field), Catch::Contains("far_anchor_max_sigma_m"));
}
