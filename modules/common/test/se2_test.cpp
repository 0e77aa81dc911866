#include <random>

#include <catch2/catch.hpp>

#include "maploc/common/se2.hpp"

using maploc::SE2;

// Group properties over random elements (Sophus style), not a handful of examples.
TEST_CASE("SE2 composition, inverse and point action are consistent", "[se2]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-10, 10), a(-M_PI, M_PI);
  for (int i = 0; i < 200; ++i) {
    const SE2 A(u(rng), u(rng), a(rng)), B(u(rng), u(rng), a(rng));
    const SE2 I = A * A.Inverse();
    REQUIRE(std::abs(I.x) < 1e-12);
    REQUIRE(std::abs(I.y) < 1e-12);
    REQUIRE(std::abs(I.theta) < 1e-12);
    const Eigen::Vector2d p(u(rng), u(rng));
    REQUIRE(((A * B) * p - A * (B * p)).norm() < 1e-9);
    const SE2 D = maploc::Between(A, A * B);
    REQUIRE(std::abs(D.x - B.x) < 1e-9);
    REQUIRE(std::abs(maploc::WrapAngle(D.theta - B.theta)) < 1e-12);
  }
}

TEST_CASE("WrapAngle maps into the half-open interval from -pi to pi", "[se2]") {
  REQUIRE(maploc::WrapAngle(M_PI) == Approx(M_PI));
  REQUIRE(maploc::WrapAngle(-M_PI) == Approx(M_PI));
  REQUIRE(maploc::WrapAngle(3 * M_PI + 0.1) == Approx(-M_PI + 0.1));
  REQUIRE(maploc::WrapAngle(0.0) == 0.0);
}
