#include <fstream>

#include <catch2/catch.hpp>

#include "maploc/common/error.hpp"
#include "maploc/common/kitti.hpp"
#include "maploc/vo/camera_model.hpp"
#include "maploc/vo/planar.hpp"
#include "maploc/eval/trajectory.hpp"
#include "maploc/common/numeric_jacobian.hpp"
#include "test_util.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc;
using namespace maploc::vo;
using namespace maploc::eval;
using maploc::NumericJacobian;
using maploc::vo::test::RandomPose;

TEST_CASE("planar projection Jacobian matches central differences", "[vo][jacobian]") {
  std::mt19937 rng(5);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Isometry3d T = RandomPose(rng, 1.0, 0.1);
    const auto J = ToPlanarJacobian(T);
    const auto Jn = NumericJacobian<3, 6>([&](const Vector6d& d) { return PlanarVector(Perturb(T, d)); }, Vector6d::Zero());
    REQUIRE((J - Jn).cwiseAbs().maxCoeff() < 1e-6);
  }
}

TEST_CASE("camera forward and left-turn motion maps to vehicle x forward and a positive heading", "[vo][planar]") {
  // Camera moves 1 m along its z (forward) and 0.2 m along -x (to its left), turning left: a left
  // turn seen from above is a rotation about the camera's -y (up) axis, i.e. negative about +y.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(-0.2, 0.0, 1.0);
  T.linear() = Eigen::AngleAxisd(-0.1, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const auto d = ToPlanar(T, Matrix6d::Identity() * 1e-4);
  REQUIRE(d.delta.x == Approx(1.0));
  REQUIRE(d.delta.y == Approx(0.2));
  REQUIRE(d.delta.theta == Approx(0.1));
  REQUIRE(d.covariance(0, 0) == Approx(1e-4));  // dx = tz: variance carried one to one
}

TEST_CASE("planar integration of the bundled ground truth follows the road to the left", "[vo][planar]") {
  const auto poses = kitti::ReadPoses(std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06/poses.txt");
  PlanarIntegrator integ;
  for (size_t i = 1; i < poses.size(); ++i) {
    const Eigen::Isometry3d d = FromKittiPose(poses[i - 1]).inverse() * FromKittiPose(poses[i]);
    integ.Add(ToPlanar(d, Matrix6d::Identity() * 1e-6));
  }
  const Eigen::Vector3d end = FromKittiPose(poses.back()).translation();
  // Vehicle x = camera z, vehicle y = -camera x (the path drifts to camera -x, i.e. left).
  REQUIRE(integ.pose().x == Approx(end.z()).margin(0.05));
  REQUIRE(integ.pose().y == Approx(-end.x()).margin(0.05));
  REQUIRE(integ.pose().y > 0);
  REQUIRE(integ.distance_m() > 0.99 * PathLength([&] {
            Trajectory t;
            for (const auto& p : poses) t.push_back(FromKittiPose(p));
            return t;
          }()).back());
  // Covariance grows monotonically with the number of integrated deltas.
  REQUIRE(integ.covariance()(0, 0) > 1e-6 * 30);
}

TEST_CASE("drift and KITTI segment metrics of a 1 percent scaled trajectory", "[vo][metrics]") {
  Trajectory gt, est;
  for (int i = 0; i < 200; ++i) {  // 199 m straight
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(0, 0, i * 1.0);
    gt.push_back(T);
    T.translation() *= 1.01;
    est.push_back(T);
  }
  const auto d = EvaluateDrift(est, gt);
  REQUIRE(d.drift_pct == Approx(1.0).epsilon(1e-9));
  REQUIRE(d.per_10m.size() == 19);
  const auto s = KittiSegmentErrors(est, gt);
  REQUIRE(s.segments > 0);
  // The devkit ends a segment at the first frame *beyond* the length, here len + 1 m, and divides
  // by the nominal length: each segment's error is 1 % x (len + 1) / len.
  double expected = 0.0;
  int count = 0;
  for (int first = 0; first < 200; first += 10)
    for (int len = 100; len <= 800; len += 100)
      if (first + len + 1 < 200) {
        expected += (len + 1.0) / len;
        ++count;
      }
  REQUIRE(s.segments == count);
  REQUIRE(s.t_rel_pct == Approx(expected / count).epsilon(1e-6));
  REQUIRE(s.r_rel_deg_per_m == Approx(0.0).margin(1e-9));
}
