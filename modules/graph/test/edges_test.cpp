// Every analytic Jacobian against central differences (algorithms.md §5.4b test 1) and the
// robust kernels' weights against the derivative of their cost.
#include <functional>
#include <random>

#include <catch2/catch.hpp>

#include "maploc/common/numeric_jacobian.hpp"
#include "maploc/graph/edges.hpp"
#include "maploc/graph/graph.hpp"

using namespace maploc;
using namespace maploc::graph;

namespace {

constexpr double kH = 1e-6;   // central-difference step
constexpr int kAngleRow = 2;  // the heading row of a pose error: its differences are wrapped

// Tolerance 1e-6 relative to the Jacobian's scale: central differences with h = 1e-6 have
// truncation error O(h^2 |f'''|) ~ 1e-12 and round-off O(eps |f| / h) ~ 1e-10 |f|.
void RequireClose(const Eigen::MatrixXd& analytic, const Eigen::MatrixXd& numeric) {
  const double scale = std::max(1.0, numeric.cwiseAbs().maxCoeff());
  INFO("analytic\n" << analytic << "\nnumeric\n" << numeric);
  REQUIRE((analytic - numeric).cwiseAbs().maxCoeff() < 1e-6 * scale);
}

SE2 RandomPose(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-20, 20), a(-M_PI, M_PI);
  return SE2(u(rng), u(rng), a(rng));
}

}  // namespace

TEST_CASE("Odometry edge Jacobians match central differences", "[graph][jacobian]") {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 200; ++trial) {
    const SE2 xi = RandomPose(rng), xj = RandomPose(rng), z = RandomPose(rng);
    Eigen::Matrix3d A, B;
    OdometryError(xi, xj, z, &A, &B);
    auto fi = [&](const Eigen::VectorXd& v) -> Eigen::VectorXd {
      return OdometryError(SE2(v[0], v[1], v[2]), xj, z, nullptr, nullptr);
    };
    auto fj = [&](const Eigen::VectorXd& v) -> Eigen::VectorXd {
      return OdometryError(xi, SE2(v[0], v[1], v[2]), z, nullptr, nullptr);
    };
    RequireClose(A, NumericJacobian(fi, xi.vector(), kH, kAngleRow));
    RequireClose(B, NumericJacobian(fj, xj.vector(), kH, kAngleRow));
  }
}

TEST_CASE("Pose-landmark edge Jacobians match central differences", "[graph][jacobian]") {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-30, 30);
  for (int trial = 0; trial < 200; ++trial) {
    const SE2 xi = RandomPose(rng);
    const Eigen::Vector2d l(u(rng), u(rng)), z(u(rng), u(rng));
    Matrix23d A;
    Eigen::Matrix2d B;
    PoseLandmarkError(xi, l, z, &A, &B);
    auto fi = [&](const Eigen::VectorXd& v) -> Eigen::VectorXd {
      return PoseLandmarkError(SE2(v[0], v[1], v[2]), l, z, nullptr, nullptr);
    };
    auto fl = [&](const Eigen::VectorXd& v) -> Eigen::VectorXd {
      return PoseLandmarkError(xi, Eigen::Vector2d(v[0], v[1]), z, nullptr, nullptr);
    };
    RequireClose(A, NumericJacobian(fi, xi.vector()));
    RequireClose(B, NumericJacobian(fl, l));
  }
}

TEST_CASE("Prior edge Jacobians match central differences", "[graph][jacobian]") {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 100; ++trial) {
    const SE2 x = RandomPose(rng), z = RandomPose(rng);
    Eigen::Matrix3d J;
    PosePriorError(x, z, &J);
    auto f = [&](const Eigen::VectorXd& v) -> Eigen::VectorXd {
      return PosePriorError(SE2(v[0], v[1], v[2]), z, nullptr);
    };
    RequireClose(J, NumericJacobian(f, x.vector(), kH, kAngleRow));
    const Eigen::Vector2d l = x.translation(), fz = z.translation();
    Eigen::Matrix2d Jl;
    PointPriorError(l, fz, &Jl);
    auto g = [&](const Eigen::VectorXd& v) -> Eigen::VectorXd {
      return PointPriorError(Eigen::Vector2d(v[0], v[1]), fz, nullptr);
    };
    RequireClose(Jl, NumericJacobian(g, l));
  }
}

TEST_CASE("Edges with exact measurements have zero error", "[graph]") {
  std::mt19937 rng(4);
  for (int trial = 0; trial < 50; ++trial) {
    const SE2 xi = RandomPose(rng), xj = RandomPose(rng);
    const Eigen::Vector3d e = OdometryError(xi, xj, Between(xi, xj), nullptr, nullptr);
    REQUIRE(e.norm() < 1e-9);
    const Eigen::Vector2d l = xj.translation();
    const Eigen::Vector2d z = xi.Inverse() * l;
    REQUIRE(PoseLandmarkError(xi, l, z, nullptr, nullptr).norm() < 1e-9);
  }
}

TEST_CASE("Odometry error wraps the angle across pi", "[graph]") {
  const SE2 xi(0, 0, M_PI - 0.05), xj(0, 0, -M_PI + 0.05);
  const Eigen::Vector3d e = OdometryError(xi, xj, SE2(0, 0, 0.1), nullptr, nullptr);
  REQUIRE(std::abs(e.z()) < 1e-12);
}

TEST_CASE("Robust kernel weights are the derivative of their cost", "[graph][kernel]") {
  for (const RobustKernel k : {RobustKernel::Huber(1.5), RobustKernel::Cauchy(2.0), RobustKernel::None()}) {
    for (double s : {0.01, 0.5, 1.0, 2.0, 7.0, 100.0, 1e4}) {
      const double h = 1e-6 * s;
      const double numeric = (k.Rho(s + h) - k.Rho(s - h)) / (2 * h);
      INFO(KernelName(k.type) << " s=" << s);
      REQUIRE(k.Weight(s) == Approx(numeric).epsilon(1e-6));
    }
  }
  // DCS (Agarwal et al. 2013): weight sc^2 with sc = min(1, 2 Phi / (Phi + s)); inliers untouched.
  const RobustKernel dcs = RobustKernel::Dcs(1.0);
  REQUIRE(dcs.Weight(0.5) == 1.0);
  REQUIRE(dcs.Weight(3.0) == Approx(0.25));
  REQUIRE(dcs.Rho(3.0) == Approx(0.75));
  // Cauchy and DCS bound the cost of a gross outlier; Huber grows only like sqrt(s).
  REQUIRE(RobustKernel::Cauchy(2.0).Rho(1e8) < 4.0 * std::log(1e8));
  REQUIRE(dcs.Rho(1e8) < 4.0);
}

TEST_CASE("Information matrices that are not positive definite are rejected", "[graph]") {
  std::string why;
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
  REQUIRE(ValidateInformation(m, 3, &why));
  m(2, 2) = -1;
  REQUIRE_FALSE(ValidateInformation(m, 3, &why));
  REQUIRE(why.find("not positive definite") != std::string::npos);
  m = Eigen::Matrix3d::Ones();  // rank 1
  REQUIRE_FALSE(ValidateInformation(m, 3, &why));
  m = Eigen::Matrix3d::Identity();
  m(0, 1) = 0.5;  // not symmetric
  REQUIRE_FALSE(ValidateInformation(m, 3, &why));
  REQUIRE(why.find("symmetric") != std::string::npos);
  Graph g;
  g.AddPose(0, SE2());
  g.AddPose(1, SE2(1, 0, 0));
  REQUIRE_THROWS_WITH(g.AddOdometryEdge(0, 1, SE2(1, 0, 0), -Eigen::Matrix3d::Identity()),
                      Catch::Contains("not positive definite"));
}
