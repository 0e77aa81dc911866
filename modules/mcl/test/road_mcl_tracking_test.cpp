// Tests of the tracker's motion and window model without place matches (road_mcl.hpp, block
// "Tracking accuracy without place matches"): the stereo scale as an Ornstein-Uhlenbeck process
// and the thinned far window. Each runs with the mechanism on and off; the bounds come from the
// process's own statistics.
#include <catch2/catch.hpp>

#include <cmath>

#include "maploc/mcl/road_mcl.hpp"
#include "straight_road.hpp"
#include "maploc/mcl/trajectory_window.hpp"

using namespace maploc;
using namespace maploc::mcl;

namespace {

// A straight east-west road y = 0, 1.8 km long (straight_road.hpp).
OwnedRoadField LongStraightRoad() { return test::StraightRoadField(3600); }

// Starts at the origin heading east (exact start pose) and drives `metres` east at 1 m per step
// with an exact stereo VO; no place match.
FilterOutput DriveEastFromPose(RoadMcl* mcl, int metres) {
  FilterInput first;
  first.has_pose_prior = true;
  first.pose_prior.x = 0.0;
  first.pose_prior.y = 0.0;
  first.pose_prior.heading_rad = 0.0;
  first.pose_prior.sigma_m = 0.5;
  first.pose_prior.heading_sigma_rad = 0.01;
  FilterOutput out = mcl->Update(first);
  for (int i = 1; i <= metres; ++i) {
    FilterInput in;
    in.utime = i * 100000;
    in.has_vo = true;
    in.vo.utime = in.utime;
    in.vo.kind = OdometryKind::kStereo;
    in.vo.dx = 1.0;
    out = mcl->Update(in);
  }
  return out;
}

}  // namespace

TEST_CASE("the stereo scale OU keeps the cloud's scale spread at its stationary std on a long straight", "[mcl]") {
  // A straight road says nothing about the scale, so the resampling never selects it. As a random
  // walk of 0.0023 / sqrt(m) the spread after 1200 m is sqrt(0.02^2 + 0.0023^2 * 1200) = 0.083
  // (the redraw after a resample draws from the spread itself and keeps it); as an OU process about
  // 1 it stays at the stationary std stereo_scale_std = 0.02 whatever the distance.
  OwnedRoadField road = LongStraightRoad();
  RoadMclParams p;
  p.num_particles = 1000;
  p.seed = 3;
  REQUIRE(p.stereo_scale_corr_m > 0.0);  // the default
  RoadMcl ou(p, road.field);
  const FilterOutput a = DriveEastFromPose(&ou, 1200);
  p.stereo_scale_corr_m = 0.0;
  RoadMcl walk(p, road.field);
  const FilterOutput b = DriveEastFromPose(&walk, 1200);
  INFO("scale std OU " << ou.scale_std() << ", random walk " << walk.scale_std() << "; x " << a.x << " / " << b.x);
  // 1000 particles: the sample std of N(0, 0.02^2) is within 10 % of it (many sigma); the weights
  // of a straight road are nearly uniform.
  REQUIRE(ou.scale_std() > 0.016);
  REQUIRE(ou.scale_std() < 0.025);
  REQUIRE(walk.scale_std() > 0.05);
  REQUIRE(std::abs(ou.scale_mean() - 1.0) < 0.01);
  REQUIRE(a.counters.reinits == 0);
}

TEST_CASE("the far window keeps thinned points beyond the window length", "[mcl]") {
  TrajectoryWindowSettings s;
  s.length_m = 100.0;
  s.spacing_m = 1.0;
  s.max_points = 400;
  s.far_length_m = 200.0;
  s.far_spacing_m = 5.0;
  TrajectoryWindow far(s);
  s.far_length_m = 0.0;
  TrajectoryWindow near(s);
  for (int i = 0; i < 800; ++i) {  // 400 m east in 0.5 m steps
    far.Append(0.5, 0.0, 0.0, 1.0);
    near.Append(0.5, 0.0, 0.0, 1.0);
  }
  far.Rebuild(1.0);
  near.Rebuild(1.0);
  // Without it: the last 100 m at 1 m (101 points and the vehicle).
  REQUIRE(near.window_m() == Approx(100.0).margin(1.0));
  REQUIRE(near.qx().size() == 102);
  // With it: 300 m; behind 100 m one point per 5 m, so 101 + 200 / 5 = 141 points and the vehicle.
  REQUIRE(far.window_m() == Approx(300.0).margin(5.0));
  const std::vector<float>& qx = far.qx();
  REQUIRE(qx.size() >= 139);
  REQUIRE(qx.size() <= 143);
  for (size_t k = 0; k + 2 < qx.size(); ++k) {  // the last point may be the vehicle's own pose
    const double back_m = -qx[k + 1], gap_m = qx[k + 1] - qx[k];
    INFO("point " << k << " at " << -qx[k] << " m behind, gap " << gap_m << " m");
    REQUIRE(gap_m > 0.0);
    if (back_m > 100.0 + 1.0) REQUIRE(gap_m >= 5.0 - 1e-3);
    if (back_m < 100.0) REQUIRE(gap_m <= 1.0 + 1e-3);
  }
  // The last 100 m are the same points with and without.
  for (size_t k = 0; k < near.qx().size(); ++k)
    REQUIRE(far.qx()[far.qx().size() - 1 - k] == Approx(near.qx()[near.qx().size() - 1 - k]).margin(1e-4));
}
