#include <algorithm>
#include <functional>
#include <random>

#include <catch2/catch.hpp>

#include "maploc/common/numeric_jacobian.hpp"
#include "maploc/common/se2.hpp"

using maploc::NumericJacobian;
using maploc::SE2;

namespace {

SE2 RandomPose(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-20, 20), a(-M_PI, M_PI);
  return SE2(u(rng), u(rng), a(rng));
}

// Tolerance relative to the Jacobian's scale: central differences with h = 1e-6 have truncation
// error O(h^2 |f'''|) ~ 1e-12 and round-off O(eps |f| / h) ~ 1e-10 |f|.
void RequireClose(const Eigen::MatrixXd& analytic, const Eigen::MatrixXd& numeric, double tol = 1e-7) {
  const double scale = std::max(1.0, numeric.cwiseAbs().maxCoeff());
  INFO("analytic\n" << analytic << "\nnumeric\n" << numeric);
  REQUIRE((analytic - numeric).cwiseAbs().maxCoeff() < tol * scale);
}

using Fn = std::function<Eigen::Vector3d(const Eigen::Vector3d&)>;
constexpr double kH = 1e-6;
constexpr int kAngle = 2;  // (x, y, theta): the heading row is wrapped

}  // namespace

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

TEST_CASE("SE2 group axioms over random elements", "[se2]") {
  std::mt19937 rng(13);
  for (int i = 0; i < 200; ++i) {
    const SE2 A = RandomPose(rng), B = RandomPose(rng), C = RandomPose(rng);
    const Eigen::Vector3d assoc = ((A * B) * C).vector() - (A * (B * C)).vector();
    REQUIRE(assoc.head<2>().norm() < 1e-9);
    REQUIRE(std::abs(maploc::WrapAngle(assoc.z())) < 1e-12);
    const SE2 I = A.Inverse() * A;
    REQUIRE(I.translation().norm() < 1e-12);
    REQUIRE(std::abs(I.theta) < 1e-12);
    const SE2 AB_inv = (A * B).Inverse(), BiAi = B.Inverse() * A.Inverse();
    REQUIRE((AB_inv.translation() - BiAi.translation()).norm() < 1e-9);
    REQUIRE(std::abs(maploc::WrapAngle(AB_inv.theta - BiAi.theta)) < 1e-12);
    REQUIRE((A.rotation() * B.rotation() - (A * B).rotation()).norm() < 1e-12);
  }
}

TEST_CASE("SE2 compose, inverse and between Jacobians match central differences", "[se2][jacobian]") {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 200; ++trial) {
    const SE2 A = RandomPose(rng), B = RandomPose(rng);
    Eigen::Matrix3d J1, J2, Ji, Jb1, Jb2;
    const SE2 C = maploc::Compose(A, B, &J1, &J2);
    REQUIRE((C.vector() - (A * B).vector()).norm() == 0.0);
    const Fn fa = [&](const Eigen::Vector3d& v) { return (SE2::FromVector(v) * B).vector(); };
    const Fn fb = [&](const Eigen::Vector3d& v) { return (A * SE2::FromVector(v)).vector(); };
    RequireClose(J1, NumericJacobian<3, 3>(fa, A.vector(), kH, kAngle));
    RequireClose(J2, NumericJacobian<3, 3>(fb, B.vector(), kH, kAngle));

    maploc::Inverse(A, &Ji);
    const Fn fi = [&](const Eigen::Vector3d& v) { return SE2::FromVector(v).Inverse().vector(); };
    RequireClose(Ji, NumericJacobian<3, 3>(fi, A.vector(), kH, kAngle));

    const SE2 D = maploc::Between(A, B, &Jb1, &Jb2);
    REQUIRE((D.vector() - maploc::Between(A, B).vector()).norm() == 0.0);
    const Fn g1 = [&](const Eigen::Vector3d& v) { return maploc::Between(SE2::FromVector(v), B).vector(); };
    const Fn g2 = [&](const Eigen::Vector3d& v) { return maploc::Between(A, SE2::FromVector(v)).vector(); };
    RequireClose(Jb1, NumericJacobian<3, 3>(g1, A.vector(), kH, kAngle));
    RequireClose(Jb2, NumericJacobian<3, 3>(g2, B.vector(), kH, kAngle));
  }
}

TEST_CASE("SE2 compose Jacobians at small motions match central differences to 1e-7", "[se2][jacobian]") {
  // The odometry case: a pose far from the origin composed with a short VO step.
  const SE2 p(1.0, -2.0, 0.7), d(0.9, 0.1, 0.05);
  Eigen::Matrix3d A, B;
  maploc::ComposeJacobians(p, d, &A, &B);
  const Fn fa = [&](const Eigen::Vector3d& v) { return (SE2::FromVector(v) * d).vector(); };
  const Fn fb = [&](const Eigen::Vector3d& v) { return (p * SE2::FromVector(v)).vector(); };
  REQUIRE((A - NumericJacobian<3, 3>(fa, p.vector())).cwiseAbs().maxCoeff() < 1e-7);
  REQUIRE((B - NumericJacobian<3, 3>(fb, d.vector())).cwiseAbs().maxCoeff() < 1e-7);
}

TEST_CASE("SE2 Jacobians: null pointers are skipped, chain rule holds", "[se2][jacobian]") {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    const SE2 A = RandomPose(rng), B = RandomPose(rng);
    Eigen::Matrix3d J1, J2, Jonly1, Jonly2;
    maploc::ComposeJacobians(A, B, &J1, &J2);
    maploc::ComposeJacobians(A, B, &Jonly1, nullptr);
    maploc::ComposeJacobians(A, B, nullptr, &Jonly2);
    REQUIRE(J1 == Jonly1);
    REQUIRE(J2 == Jonly2);
    // Between(A, B) = Inverse(A) * B: d/dA = J_first(Inverse(A), B) * J_inverse(A).
    Eigen::Matrix3d Ji, Jc1, Jb1;
    const SE2 Ai = maploc::Inverse(A, &Ji);
    maploc::ComposeJacobians(Ai, B, &Jc1, nullptr);
    maploc::Between(A, B, &Jb1, nullptr);
    RequireClose(Jb1, Jc1 * Ji, 1e-9);
    // A * A^-1 = identity for every A: J_first + J_second J_inverse = 0.
    maploc::ComposeJacobians(A, Ai, &J1, &J2);
    RequireClose(J1 + J2 * Ji, Eigen::Matrix3d::Zero(), 1e-9);
  }
}

TEST_CASE("NumericJacobian: fixed and dynamic sizes agree on a linear map", "[se2][jacobian]") {
  Eigen::Matrix<double, 2, 3> M;
  M << 1, 2, 3, -4, 5, 0.5;
  const auto Jf = NumericJacobian<2, 3>([&](const Eigen::Vector3d& x) -> Eigen::Vector2d { return M * x; },
                                        Eigen::Vector3d(0.1, 0.2, 0.3));
  const Eigen::MatrixXd Jd = NumericJacobian([&](const Eigen::VectorXd& x) -> Eigen::VectorXd { return M * x; },
                                             Eigen::Vector3d(0.1, 0.2, 0.3));
  RequireClose(Jf, M, 1e-9);
  RequireClose(Jd, M, 1e-9);
}

TEST_CASE("WrapAngle maps into the half-open interval from -pi to pi", "[se2]") {
  REQUIRE(maploc::WrapAngle(M_PI) == Approx(M_PI));
  REQUIRE(maploc::WrapAngle(-M_PI) == Approx(M_PI));
  REQUIRE(maploc::WrapAngle(3 * M_PI + 0.1) == Approx(-M_PI + 0.1));
  REQUIRE(maploc::WrapAngle(0.0) == 0.0);
}
