#include <cmath>
#include <limits>

#include <catch2/catch.hpp>

#include "maploc/common/error.hpp"
#include "maploc/landmarks/motion.hpp"
#include "maploc/landmarks/odometry_buffer.hpp"

using namespace maploc::landmarks;
using maploc::OdometryIncrement;
using maploc::SE2;

namespace {

// A VO stream at 10 Hz on a circle: every frame moves 0.5 m and turns 0.02 rad.
struct Stream {
  Eigen::Matrix3d cov = Eigen::Vector3d(1e-4, 4e-4, 1e-6).asDiagonal();
  SE2 step{0.5, 0.0, 0.02};
  SE2 T;
  int64_t utime = 1000000;
  OdometryIncrement Next() {
    OdometryIncrement s;
    s.prev_utime = utime;
    utime += 100000;
    T = T * step;
    s.utime = utime;
    s.T_odom_body = T;
    s.cov = cov;
    return s;
  }
};

// The first sample of a stream without a motion (prev_utime = utime, as the VO's first frame):
// it gives the pose at its own time only.
OdometryIncrement First() {
  OdometryIncrement s;
  s.utime = 1000000;
  s.prev_utime = 1000000;
  return s;
}

}  // namespace

TEST_CASE("Scan at each VO frame gets that frame's pose and covariance", "[landmarks][odometry]") {
  OdometryBuffer buf{OdometryParams{}};
  Stream st;
  REQUIRE(buf.Add(First()));
  MotionInput m;
  REQUIRE(buf.MotionAt(1000000, &m));
  REQUIRE(m.cov_rel.isZero());  // first query: no previous scan
  for (int k = 0; k < 20; ++k) {
    REQUIRE(buf.Add(st.Next()));
    REQUIRE(buf.MotionAt(st.utime, &m));
    REQUIRE(m.T_odom_body.x == Approx(st.T.x));
    REQUIRE(m.T_odom_body.theta == Approx(st.T.theta));
    REQUIRE((m.cov_rel - st.cov).norm() < 1e-15);
  }
}

TEST_CASE("Scans between VO frames interpolate and compound the motion", "[landmarks][odometry]") {
  OdometryBuffer buf{OdometryParams{}};
  Stream st;
  REQUIRE(buf.Add(First()));
  MotionInput m;
  REQUIRE(buf.MotionAt(1000000, &m));
  for (int k = 0; k < 3; ++k) REQUIRE(buf.Add(st.Next()));
  // Half-way through the second frame: pose = frame 1 then half of the step.
  REQUIRE(buf.MotionAt(1150000, &m));
  const SE2 expected = st.step * SE2(0.25, 0.0, 0.01);
  REQUIRE(m.T_odom_body.x == Approx(expected.x));
  REQUIRE(m.T_odom_body.y == Approx(expected.y));
  REQUIRE(m.T_odom_body.theta == Approx(expected.theta));
  // Covariance: one full step compounded with half a step's (random-walk) covariance.
  SE2 T;
  Eigen::Matrix3d cov;
  Compound(st.step, st.cov, SE2(0.25, 0.0, 0.01), 0.5 * st.cov, &T, &cov);
  REQUIRE((m.cov_rel - cov).norm() < 1e-12);
  // The next scan at frame 3 covers the remaining half plus one step, from the 1.15 s pose.
  REQUIRE(buf.MotionAt(1300000, &m));
  Eigen::Matrix3d cov2;
  Compound(SE2(0.25, 0.0, 0.01), 0.5 * st.cov, st.step, st.cov, &T, &cov2);
  REQUIRE((m.cov_rel - cov2).norm() < 1e-12);
  REQUIRE(m.T_odom_body.x == Approx(st.T.x));
}

TEST_CASE("A lost VO message keeps the pose and scales the covariance", "[landmarks][odometry]") {
  OdometryBuffer buf{OdometryParams{}};
  Stream st;
  REQUIRE(buf.Add(First()));
  MotionInput m;
  REQUIRE(buf.MotionAt(1000000, &m));
  st.Next();                  // lost
  OdometryIncrement s = st.Next();  // covers 0.2 s, its own cov is for one 0.1 s frame
  REQUIRE(buf.Add(s));
  REQUIRE(buf.counters().gaps == 1);
  REQUIRE(buf.MotionAt(s.utime, &m));
  REQUIRE(m.T_odom_body.x == Approx(st.T.x));
  REQUIRE((m.cov_rel - 2.0 * st.cov).norm() < 1e-15);
  // STATUS_LOST adds the configured variance.
  OdometryIncrement lost = st.Next();
  lost.status = maploc::OdometryStatus::kLost;
  REQUIRE(buf.Add(lost));
  REQUIRE(buf.MotionAt(lost.utime, &m));
  REQUIRE(m.cov_rel(0, 0) == Approx(st.cov(0, 0) + 0.25));
}

TEST_CASE("Garbage VO samples and impossible queries are counted, never thrown", "[landmarks][odometry]") {
  OdometryParams p;
  p.max_extrapolation_us = 50000;
  OdometryBuffer buf(p);
  MotionInput m;
  REQUIRE_FALSE(buf.MotionAt(1000000, &m));  // nothing yet
  OdometryIncrement bad = First();
  bad.T_odom_body.x = std::numeric_limits<double>::quiet_NaN();
  REQUIRE_FALSE(buf.Add(bad));
  bad = First();
  bad.cov(1, 1) = -1.0;
  REQUIRE_FALSE(buf.Add(bad));
  REQUIRE(buf.counters().invalid == 2);
  REQUIRE(buf.Add(First()));
  REQUIRE_FALSE(buf.Add(First()));  // same utime again
  REQUIRE(buf.counters().out_of_order == 1);
  REQUIRE_FALSE(buf.MotionAt(900000, &m));   // before the buffer
  REQUIRE(buf.MotionAt(1040000, &m));        // held within 50 ms
  REQUIRE(buf.counters().extrapolated == 1);
  REQUIRE_FALSE(buf.MotionAt(1100000, &m));  // 100 ms after the last VO
  REQUIRE_FALSE(buf.MotionAt(1020000, &m));  // older than the previous query
  REQUIRE(buf.counters().reversed == 1);
  REQUIRE(buf.counters().no_pose == 3);
  OdometryParams q;
  q.capacity = 1;
  REQUIRE_THROWS_AS(OdometryBuffer(q), maploc::Error);
}

TEST_CASE("The buffer stays bounded on a long stream", "[landmarks][odometry]") {
  OdometryParams p;
  p.capacity = 8;
  OdometryBuffer buf(p);
  Stream st;
  REQUIRE(buf.Add(First()));
  MotionInput m;
  for (int k = 0; k < 1000; ++k) REQUIRE(buf.Add(st.Next()));  // no query: the ring overwrites
  REQUIRE(buf.MotionAt(st.utime, &m));
  REQUIRE(m.T_odom_body.x == Approx(st.T.x));
}

TEST_CASE("The first VO sample also gives the pose of its previous frame", "[landmarks][odometry]") {
  OdometryBuffer buf{OdometryParams{}};
  OdometryIncrement s;
  s.utime = 1100000;
  s.prev_utime = 1000000;
  s.set_T_prev_cur(SE2(0.5, 0.1, 0.02));
  s.T_odom_body = SE2(3.0, 2.0, 0.5) * s.T_prev_cur();  // the VO started at (3, 2, 0.5)
  s.cov = Eigen::Vector3d(1e-4, 1e-4, 1e-6).asDiagonal();
  REQUIRE(buf.Add(s));
  MotionInput m;
  REQUIRE(buf.MotionAt(1000000, &m));
  REQUIRE(m.T_odom_body.x == Approx(3.0));
  REQUIRE(m.T_odom_body.y == Approx(2.0));
  REQUIRE(m.T_odom_body.theta == Approx(0.5));
  REQUIRE(buf.MotionAt(1100000, &m));
  REQUIRE((m.cov_rel - s.cov).norm() < 1e-15);
}
