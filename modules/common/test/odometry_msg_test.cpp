#include <cmath>

#include <catch2/catch.hpp>

#include "maploc/common/odometry_msg.hpp"

using namespace maploc;

TEST_CASE("VO_DELTA converts field by field into the odometry increment", "[common][odometry]") {
  vo_delta_t m{};
  m.utime = 1'000'200'000;
  m.prev_utime = 1'000'100'000;
  m.seq = 7;
  m.status = vo_delta_t::STATUS_DEGRADED;
  m.kind = vo_delta_t::KIND_MONO;
  m.dx = 0.9;
  m.dy = -0.05;
  m.dheading = 0.01;
  for (int k = 0; k < 9; ++k) m.cov_planar[k] = 0.1 * (k + 1);
  m.odom_x = 12.0;
  m.odom_y = -3.0;
  m.odom_heading = 4.0;  // outside (-pi, pi]: the pose wraps it
  m.ground_scale = 1.5f;
  const OdometryIncrement o = OdometryFromMsg(m);
  REQUIRE(o.utime == m.utime);
  REQUIRE(o.prev_utime == m.prev_utime);
  REQUIRE(o.seq == 7);
  REQUIRE(o.status == OdometryStatus::kDegraded);
  REQUIRE(o.kind == OdometryKind::kMono);
  REQUIRE(!o.lost());
  REQUIRE(o.dx == m.dx);
  REQUIRE(o.dy == m.dy);
  REQUIRE(o.dheading == m.dheading);  // raw, not re-wrapped
  REQUIRE(o.cov(0, 1) == m.cov_planar[1]);
  REQUIRE(o.cov(1, 0) == m.cov_planar[3]);
  REQUIRE(o.cov(2, 2) == m.cov_planar[8]);
  REQUIRE(o.ground_scale == 1.5);
  REQUIRE(o.T_odom_body.x == 12.0);
  REQUIRE(o.T_odom_body.theta == Approx(4.0 - 2 * M_PI));
  const SE2 d = o.T_prev_cur();
  REQUIRE(d.x == m.dx);
  REQUIRE(d.theta == WrapAngle(m.dheading));
}

TEST_CASE("A lost VO_DELTA is lost, a non-finite odometry heading becomes NaN", "[common][odometry]") {
  vo_delta_t m{};
  m.status = vo_delta_t::STATUS_LOST;
  m.odom_heading = INFINITY;
  const OdometryIncrement o = OdometryFromMsg(m);
  REQUIRE(o.lost());
  REQUIRE(std::isnan(o.T_odom_body.theta));
}
