#include <random>

#include <catch2/catch.hpp>

#include "maploc/landmarks/motion.hpp"

using maploc::SE2;
using namespace maploc::landmarks;

// The compounding Jacobians themselves (maploc::ComposeJacobians) are checked in
// modules/common/test/se2_test.cpp.

TEST_CASE("Drift Jacobian matches central differences of the exact drifted point", "[landmarks][motion]") {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-30, 30), a(-3, 3), s(-2, 2), sa(-0.3, 0.3);
  const double h = 1e-6;
  for (int trial = 0; trial < 200; ++trial) {
    const SE2 T_odom_prev(u(rng), u(rng), a(rng));
    const SE2 T_prev_cur(s(rng), s(rng), sa(rng));
    const Eigen::Vector2d p(u(rng), u(rng));
    const Eigen::Matrix<double, 2, 3> G = DriftJacobian(T_odom_prev, T_odom_prev * T_prev_cur, p);
    REQUIRE((DriftedPoint(T_odom_prev, T_prev_cur, p, Eigen::Vector3d::Zero()) - p).norm() < 1e-9);
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d e = Eigen::Vector3d::Zero();
      e(k) = h;
      const Eigen::Vector2d num = (DriftedPoint(T_odom_prev, T_prev_cur, p, e) -
                                   DriftedPoint(T_odom_prev, T_prev_cur, p, -e)) / (2 * h);
      REQUIRE((G.col(k) - num).norm() < 1e-5 * (1.0 + p.norm()));
    }
  }
}

TEST_CASE("Compounded covariance of independent steps grows as a random walk", "[landmarks][motion]") {
  // Straight line of n unit steps with only lateral noise sigma: the final lateral variance is
  // n sigma², and with heading noise the lateral variance picks up sum_k (n-k)² sigma_th².
  const int n = 10;
  const double sy2 = 0.01, sth2 = 1e-4;
  Eigen::Matrix3d step_cov = Eigen::Matrix3d::Zero();
  step_cov(1, 1) = sy2;
  step_cov(2, 2) = sth2;
  SE2 T;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int k = 0; k < n; ++k) Compound(T, cov, SE2(1.0, 0.0, 0.0), step_cov, &T, &cov);
  double expected_yy = n * sy2;
  for (int k = 1; k < n; ++k) expected_yy += static_cast<double>(k) * k * sth2;
  REQUIRE(cov(1, 1) == Approx(expected_yy).epsilon(1e-9));
  REQUIRE(cov(2, 2) == Approx(n * sth2).epsilon(1e-12));
  REQUIRE(cov(0, 0) == Approx(0.0).margin(1e-15));
}
