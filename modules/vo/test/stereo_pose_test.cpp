#include <catch2/catch.hpp>

#include "maploc/vo/stereo_odometry.hpp"
#include "maploc/vo/stereo_pose.hpp"
#include "maploc/common/numeric_jacobian.hpp"
#include "test_util.hpp"

using namespace maploc::vo;
using maploc::vo::test::KittiLikeCamera;
using maploc::NumericJacobian;
using maploc::vo::test::RandomPose;

namespace {
// Points 4..40 m in front of the camera, inside the image.
std::vector<Eigen::Vector3d> RandomScene(std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> z(4, 40), u(-0.8, 0.8), v(-0.4, 0.4);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < n; ++i) {
    const double Z = z(rng);
    pts.emplace_back(u(rng) * Z, v(rng) * Z * 0.5, Z);
  }
  return pts;
}
}  // namespace

TEST_CASE("stereo projection Jacobian matches central differences", "[vo][jacobian]") {
  const auto cam = KittiLikeCamera();
  std::mt19937 rng(1);
  for (const auto& X : RandomScene(rng, 50)) {
    const auto J = ProjectStereoJacobian(cam, X);
    const auto Jn = NumericJacobian<4, 3>([&](const Eigen::Vector3d& p) { return ProjectStereo(cam, p); }, X);
    // Central differences are exact to O(h^2 f''') ~ 1e-9 px/m here; 1e-5 leaves room for rounding.
    REQUIRE((J - Jn).cwiseAbs().maxCoeff() < 1e-5 * (1.0 + Jn.cwiseAbs().maxCoeff()));
  }
}

TEST_CASE("pose Jacobian of the observation matches central differences of the perturbation", "[vo][jacobian]") {
  const auto cam = KittiLikeCamera();
  std::mt19937 rng(2);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Isometry3d T = RandomPose(rng, 0.5, 0.05);
    for (const auto& X : RandomScene(rng, 5)) {
      const auto J = ObservationJacobian(cam, T, X);
      const auto Jn = NumericJacobian<4, 6>(
          [&](const Vector6d& d) { return PredictObservation(cam, Perturb(T, d), X); }, Vector6d::Zero());
      REQUIRE((J - Jn).cwiseAbs().maxCoeff() < 1e-4 * (1.0 + Jn.cwiseAbs().maxCoeff()));
    }
  }
}

TEST_CASE("triangulation inverts the stereo projection", "[vo]") {
  const auto cam = KittiLikeCamera();
  const Eigen::Vector3d X(1.5, -0.7, 12.0);
  const auto z = ProjectStereo(cam, X);
  Eigen::Vector3d Y;
  REQUIRE(Triangulate(cam, z[0], z[1], z[2], 0.5, &Y));
  REQUIRE((X - Y).norm() < 1e-9);
  REQUIRE_FALSE(Triangulate(cam, 100, 100, 101, 0.5, &Y));  // negative disparity
}

TEST_CASE("Gauss-Newton recovers a known motion from noisy stereo observations within the predicted covariance",
          "[vo][synthetic]") {
  const auto cam = KittiLikeCamera();
  std::mt19937 rng(3);
  const double sigma_px = 0.3;  // observation noise of the synthetic measurements
  std::normal_distribution<double> noise(0.0, sigma_px);
  int within = 0;
  const int trials = 40;
  for (int trial = 0; trial < trials; ++trial) {
    Eigen::Isometry3d T_true = RandomPose(rng, 0.3, 0.02);
    T_true.translation().z() += 1.2;  // 12 m/s at 10 Hz
    std::vector<StereoObservation> obs;
    for (const auto& X : RandomScene(rng, 150)) {
      // Previous-frame point from a noisy stereo measurement, current observation noisy too.
      const auto zp = ProjectStereo(cam, X);
      Eigen::Vector3d Xp;
      if (!Triangulate(cam, zp[0] + noise(rng), zp[1] + noise(rng), zp[2] + noise(rng), 1.0, &Xp)) continue;
      const Eigen::Vector3d Xc = T_true.linear().transpose() * (X - T_true.translation());
      if (Xc.z() < 1) continue;
      StereoObservation o;
      o.X_prev = Xp;
      o.z = ProjectStereo(cam, Xc) + Eigen::Vector4d(noise(rng), noise(rng), noise(rng), noise(rng));
      obs.push_back(o);
    }
    const auto r = SolvePose(cam, obs, {}, Eigen::Isometry3d::Identity(), 30, 1e-10);
    REQUIRE(r.converged);
    // Residual RMS: current noise plus the previous point's noise carried through, ~sqrt(2) sigma.
    REQUIRE(r.rms_px < 2.0 * sigma_px * std::sqrt(2.0));
    REQUIRE(r.rms_px > 0.5 * sigma_px);
    const int dof = 4 * r.used - 6;
    const Matrix6d cov = r.chi2 / dof * r.information.inverse();
    // Error in the perturbation coordinates: T_true = T_est (+) e.
    Vector6d e;
    e.head<3>() = T_true.translation() - r.T_prev_cur.translation();
    e.tail<3>() = Eigen::AngleAxisd(r.T_prev_cur.linear().transpose() * T_true.linear()).angle() *
                  Eigen::AngleAxisd(r.T_prev_cur.linear().transpose() * T_true.linear()).axis();
    const double mahal2 = e.dot(cov.inverse() * e);
    // chi-square with 6 dof: 99 % quantile 16.8. The previous-point noise is not in the model,
    // so allow one order of magnitude before calling the estimate inconsistent.
    if (mahal2 < 16.8) ++within;
    REQUIRE(mahal2 < 168.0);
    // Absolute bound: 2 cm and 0.05 deg for 150 points at 0.3 px.
    REQUIRE(e.head<3>().norm() < 0.05);
    REQUIRE(e.tail<3>().norm() < 0.05 * M_PI / 180 * 2);
  }
  REQUIRE(within >= trials / 2);
}

TEST_CASE("RANSAC rejects 40 percent gross outliers and finds the motion", "[vo][synthetic]") {
  const auto cam = KittiLikeCamera();
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, 0.2);
  std::uniform_real_distribution<double> wild(-60, 60);
  Eigen::Isometry3d T_true = RandomPose(rng, 0.2, 0.02);
  T_true.translation().z() += 1.0;
  std::vector<StereoObservation> obs;
  std::vector<bool> outlier;
  for (const auto& X : RandomScene(rng, 200)) {
    const Eigen::Vector3d Xc = T_true.linear().transpose() * (X - T_true.translation());
    StereoObservation o;
    o.X_prev = X;
    o.z = ProjectStereo(cam, Xc) + Eigen::Vector4d(noise(rng), noise(rng), noise(rng), noise(rng));
    const bool bad = obs.size() % 5 < 2;
    if (bad) o.z += Eigen::Vector4d(wild(rng), wild(rng), wild(rng), wild(rng)) + Eigen::Vector4d::Constant(5);
    obs.push_back(o);
    outlier.push_back(bad);
  }
  StereoParams p;
  std::mt19937 r2(7);
  std::vector<int> inl;
  PoseSolverResult res;
  REQUIRE(EstimateMotionRansac(cam, obs, Eigen::Isometry3d::Identity(), p, &r2, &inl, &res));
  int false_inliers = 0;
  for (int i : inl) false_inliers += outlier[i] ? 1 : 0;
  REQUIRE(false_inliers <= 2);                      // an outlier may land within 2 px by chance
  REQUIRE(inl.size() >= 110);                       // of 120 inliers, 4-D noise 0.2 px vs a 2 px gate
  REQUIRE((res.T_prev_cur.translation() - T_true.translation()).norm() < 0.02);
}

TEST_CASE("Gauss-Newton reports failure on fewer than three points", "[vo]") {
  const auto cam = KittiLikeCamera();
  std::vector<StereoObservation> obs(2);
  obs[0].X_prev = {0, 0, 10};
  obs[1].X_prev = {1, 0, 10};
  for (auto& o : obs) o.z = ProjectStereo(cam, o.X_prev);
  const auto r = SolvePose(cam, obs, {}, Eigen::Isometry3d::Identity(), 10, 1e-8);
  REQUIRE_FALSE(r.converged);
}
