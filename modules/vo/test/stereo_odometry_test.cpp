#include <cmath>
#include <random>

#include <catch2/catch.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "maploc/common/kitti.hpp"
#include "maploc/vo/stereo_odometry.hpp"
#include "maploc/eval/trajectory.hpp"
#include "render.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc;
using namespace maploc::vo;
using namespace maploc::eval;

using namespace maploc::vo::test;

TEST_CASE("stereo VO recovers a known motion from rendered noisy stereo images", "[vo][synthetic]") {
  const auto cam = SynthCamera();
  const auto dT = Motion1();
  StereoOdometry vo(cam);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int k = 0; k < 4; ++k) {
    const auto m = vo.Process(Render(cam, T, false, 2.0, 10 + k), Render(cam, T, true, 2.0, 20 + k), 100000 * k);
    if (k == 0) {
      REQUIRE(m.status == Status::kLost);  // first frame: nothing to compare with
    } else {
      INFO("frame " << k << " reason " << m.reason << " inliers " << m.inliers);
      REQUIRE(m.status == Status::kOk);
      const Eigen::Vector3d et = m.T_prev_cur.translation() - dT.translation();
      const double er = Eigen::AngleAxisd(m.T_prev_cur.linear().transpose() * dT.linear()).angle();
      // Tolerance from the measurement noise: LK on 2-grey-level noise and 2x2-supersampled edges
      // is good to ~0.1 px; with ~100 points at 5-40 m the motion is known to about 1 cm and
      // 0.02 deg (the covariance the VO reports says the same, checked below).
      REQUIRE(et.norm() < 0.03);
      REQUIRE(er < 0.1 * M_PI / 180);
      for (int i = 0; i < 3; ++i) REQUIRE(std::abs(et[i]) < 6 * std::sqrt(m.covariance(i, i)) + 0.005);
      REQUIRE(m.inliers > 50);
      REQUIRE(m.reproj_rms_px < 1.0);
    }
    T = T * dT;
  }
}

TEST_CASE("degenerate input gives a status and no crash", "[vo][degenerate]") {
  const auto cam = SynthCamera();
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  const cv::Mat L0 = Render(cam, I, false, 1.0, 1), R0 = Render(cam, I, true, 1.0, 2);
  const cv::Mat L1 = Render(cam, Motion1(), false, 1.0, 3), R1 = Render(cam, Motion1(), true, 1.0, 4);
  const cv::Mat black = cv::Mat::zeros(cam.height, cam.width, CV_8UC1);

  SECTION("black frames are lost, then the VO recovers") {
    StereoOdometry vo(cam);
    REQUIRE(vo.Process(black, black, 0).status == Status::kLost);
    REQUIRE(vo.Process(L0, R0, 1).status == Status::kLost);  // restarts: first frame of a new track
    const auto m = vo.Process(L1, R1, 2);
    REQUIRE(m.status == Status::kOk);
    const auto m2 = vo.Process(black, black, 3);
    REQUIRE(m2.status == Status::kLost);
    REQUIRE(std::string(m2.reason).find("no features") != std::string::npos);
  }
  SECTION("identical frames give zero motion") {
    StereoOdometry vo(cam);
    vo.Process(L0, R0, 0);
    const auto m = vo.Process(L0, R0, 1);
    REQUIRE(m.status == Status::kOk);
    REQUIRE(m.T_prev_cur.translation().norm() < 0.005);  // LK on identical images returns the same positions
  }
  SECTION("left and right swapped: no positive disparity, lost") {
    StereoOdometry vo(cam);
    vo.Process(L0, R0, 0);
    const auto m = vo.Process(R1, L1, 1);
    REQUIRE(m.status == Status::kLost);
  }
  SECTION("wrong size, wrong type and empty images are rejected without losing the track") {
    StereoOdometry vo(cam);
    vo.Process(L0, R0, 0);
    cv::Mat small;
    cv::resize(L1, small, cv::Size(320, 160));
    auto m = vo.Process(small, small, 1);
    REQUIRE(m.status == Status::kLost);
    REQUIRE(std::string(m.reason).find("size") != std::string::npos);
    cv::Mat color(cam.height, cam.width, CV_8UC3, cv::Scalar(1, 2, 3));
    REQUIRE(vo.Process(color, color, 1).status == Status::kLost);
    REQUIRE(vo.Process(cv::Mat(), R1, 1).status == Status::kLost);
    REQUIRE(vo.Process(L1, small, 1).status == Status::kLost);
    m = vo.Process(L1, R1, 1);
    REQUIRE(m.status == Status::kOk);
    REQUIRE((m.T_prev_cur.translation() - Motion1().translation()).norm() < 0.03);
  }
}

TEST_CASE("real KITTI 06 frames: trajectory against ground truth", "[vo][kitti]") {
  const auto seq = kitti::OpenSequence(std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06");
  const auto cam = CameraModelFromKitti(seq.dir + "/calib.txt");
  StereoOdometry vo(cam);
  Trajectory est{Eigen::Isometry3d::Identity()}, gt;
  int lost = 0;
  std::vector<double> rot_err;
  for (size_t i = 0; i < seq.size(); ++i) {
    const auto m = vo.Process(cv::imread(seq.left_images[i], cv::IMREAD_GRAYSCALE),
                              cv::imread(seq.right_images[i], cv::IMREAD_GRAYSCALE), static_cast<int64_t>(i) * 100000);
    gt.push_back(FromKittiPose(seq.poses[i]));
    if (i == 0) continue;
    if (m.status == Status::kLost) ++lost;
    est.push_back(est.back() * m.T_prev_cur);
    const Eigen::Isometry3d dg = gt[i - 1].inverse() * gt[i];
    rot_err.push_back(Eigen::AngleAxisd(m.T_prev_cur.linear().transpose() * dg.linear()).angle() * 180 / M_PI);
  }
  REQUIRE(lost == 0);
  const auto d = EvaluateDrift(est, gt);
  INFO("drift " << d.drift_pct << " % over " << d.path_length_m << " m");
  REQUIRE(d.path_length_m > 40);
  // VISO2-S, the design class this VO belongs to, has 2.44 % KITTI translational error
  // (algorithms.md 2.5); a working stereo VO stays within 2 % on 47 m of straight road, a
  // sign/scale/axis bug gives tens of percent.
  REQUIRE(d.drift_pct < 2.0);
  // VISO2-S rotation error 0.0114 deg/m at 1.2 m per frame is ~0.014 deg per frame; median < 0.1 deg.
  std::nth_element(rot_err.begin(), rot_err.begin() + rot_err.size() / 2, rot_err.end());
  REQUIRE(rot_err[rot_err.size() / 2] < 0.1);
}
