#include <cmath>
#include <random>

#include <catch2/catch.hpp>

#include "maploc/vo/mono_odometry.hpp"
#include "render.hpp"

using namespace maploc::vo;
using namespace maploc::vo::test;

TEST_CASE("ground height vote finds the road plane among off-plane points", "[vo][mono]") {
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::uniform_real_distribution<double> z(5, 30), x(-3, 3), off(0.2, 1.2);
  std::vector<cv::Point3d> pts;
  for (int i = 0; i < 120; ++i) pts.emplace_back(x(rng), 1.5 + noise(rng), z(rng));  // road, 1.5 units below
  for (int i = 0; i < 50; ++i) pts.emplace_back(x(rng), off(rng), z(rng));           // cars, kerbs, walls
  // The kernel width is median/50 ~ 0.03; the plane's noise is 0.01: the vote lands within 0.03.
  REQUIRE(GroundHeightVote(pts, 0.0) == Approx(1.5).margin(0.03));
  // A camera pitched down by b = 5 deg (pitch = -b) has z_cam = (0, sin b, cos b) and
  // y_cam = (0, cos b, -sin b) in level coordinates: y = cos b y0 - sin b z0, z = sin b y0 + cos b z0.
  const double pitch = -5.0 * M_PI / 180;
  std::vector<cv::Point3d> pitched;
  for (const auto& p : pts) {
    const double c = std::cos(-pitch), s = std::sin(-pitch);
    pitched.emplace_back(p.x, c * p.y - s * p.z, s * p.y + c * p.z);
  }
  REQUIRE(GroundHeightVote(pitched, pitch) == Approx(1.5).margin(0.03));
  REQUIRE(GroundHeightVote({}, 0.0) == 0.0);
}

TEST_CASE("mono VO recovers rotation, translation direction and ground scale on rendered frames", "[vo][mono][synthetic]") {
  CameraModel cam = SynthCamera();
  MonoParams p;
  p.camera_height_m = 1.6;  // the rendered road is 1.6 m below the camera
  MonoOdometry vo(cam, p);
  const auto dT = Motion1();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int k = 0; k < 4; ++k) {
    const auto m = vo.Process(Render(cam, T, false, 2.0, 30 + k), 100000 * k);
    if (k > 0) {
      INFO("frame " << k << " " << m.reason << " inliers " << m.inliers);
      REQUIRE(m.status != Status::kLost);
      const double rot_err = Eigen::AngleAxisd(m.T_prev_cur.linear().transpose() * dT.linear()).angle() * 180 / M_PI;
      const double dir_err =
          std::acos(std::clamp(m.T_prev_cur.translation().normalized().dot(dT.translation().normalized()), -1.0, 1.0)) *
          180 / M_PI;
      // Tolerances from the geometry: the RANSAC gate of 1 px over a 400 px focal length is
      // 0.14 deg per track; the essential matrix is not refined afterwards, so allow 0.25 deg,
      // still 8x below the 2 deg turn (an axis or sign error fails by degrees). The direction
      // from ~20 px of parallax is ~20x less certain than 1 px / 400 px.
      REQUIRE(rot_err < 0.25);
      REQUIRE(dir_err < 1.5);
      REQUIRE(std::abs(m.T_prev_cur.translation().norm() - 1.0) < 1e-9);  // unit scale
      // Ground scale: metres per unit translation = true |t| (1.0012 m): within 10 %.
      REQUIRE(m.ground_scale == Approx(dT.translation().norm()).epsilon(0.10));
    }
    T = T * dT;
  }
}

TEST_CASE("mono VO degenerate input gives a status", "[vo][mono][degenerate]") {
  CameraModel cam = SynthCamera();
  MonoOdometry vo(cam);
  const cv::Mat black = cv::Mat::zeros(cam.height, cam.width, CV_8UC1);
  REQUIRE(vo.Process(black, 0).status == Status::kLost);
  REQUIRE(vo.Process(black, 1).status == Status::kLost);
  REQUIRE(vo.Process(cv::Mat(), 2).status == Status::kLost);
  const cv::Mat img = Render(cam, Eigen::Isometry3d::Identity(), false, 1.0, 5);
  vo.Process(img, 3);
  const auto m = vo.Process(img, 4);  // identical frames: no parallax
  REQUIRE(m.status != Status::kOk);
}

TEST_CASE("ground plane fit recovers the camera height of a tilted road with outliers", "[vo][mono]") {
  std::mt19937 rng(12);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::uniform_real_distribution<double> z(5, 30), x(-3, 3), off(0.2, 1.2);
  const double b = 2.0 * M_PI / 180;  // camera pitched 2 deg down: a fixed-pitch vote is biased
  std::vector<cv::Point3d> pts;
  auto add = [&](double x0, double y0, double z0) {
    pts.emplace_back(x0, std::cos(b) * y0 - std::sin(b) * z0, std::sin(b) * y0 + std::cos(b) * z0);
  };
  for (int i = 0; i < 120; ++i) add(x(rng), 1.5 + noise(rng), z(rng));
  for (int i = 0; i < 40; ++i) add(x(rng), off(rng), z(rng));
  // 120 inliers with 0.01 noise: the least-squares plane distance is good to ~0.01/sqrt(120) plus
  // the tilt of the fitted normal; 0.02 is generous and far below the 2 deg bias (~0.3 at 10 m).
  REQUIRE(GroundPlaneDistance(pts) == Approx(1.5).margin(0.02));
  REQUIRE(GroundPlaneDistance({}) == 0.0);
}
