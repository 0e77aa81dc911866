#pragma once
// Readers for the KITTI odometry folder layout (calib.txt, times.txt, poses.txt, image_0/1) and
// the per-frame GPS CSV of ../shared/data/kitti_gps_osm_karlsruhe. Every reader throws
// maploc::Error naming the file, the line and what was expected.
#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace maploc::kitti {

/// Rectified stereo calibration from the P0/P1 rows of calib.txt.
struct StereoCalibration {
  double fx = 0, fy = 0, cx = 0, cy = 0;  // [px]
  double baseline_m = 0;                   // from P1(0,3) = -fx * baseline
  Eigen::Matrix<double, 3, 4> P0 = Eigen::Matrix<double, 3, 4>::Zero();
  Eigen::Matrix<double, 3, 4> P1 = Eigen::Matrix<double, 3, 4>::Zero();
};

/// A 3x4 row-major pose: the left camera of frame i in the frame of camera 0 (KITTI convention:
/// x right, y down, z forward).
using Pose34 = Eigen::Matrix<double, 3, 4, Eigen::RowMajor>;

StereoCalibration ReadCalibration(const std::string& calib_txt);
std::vector<double> ReadTimes(const std::string& times_txt);     // [s] from the sequence start
std::vector<Pose34> ReadPoses(const std::string& poses_txt);

struct GpsRow {
  int frame = 0;
  double lat_deg = 0, lon_deg = 0, alt_m = 0;
};
/// CSV with header `frame,raw_frame,lat_deg,lon_deg,alt_m` (extra columns are ignored).
std::vector<GpsRow> ReadGpsCsv(const std::string& csv);

/// A KITTI odometry folder: image_0/ and image_1/ (000000.png ...), calib.txt, times.txt and
/// optionally poses.txt (ground truth).
struct Sequence {
  std::string dir;
  StereoCalibration calib;
  std::vector<double> times_s;
  std::vector<Pose34> poses;           // empty when the folder has no poses.txt
  std::vector<std::string> left_images;
  std::vector<std::string> right_images;
  size_t size() const { return left_images.size(); }
};
/// Opens a folder; throws when calib.txt, times.txt or the images are missing or inconsistent.
Sequence OpenSequence(const std::string& dir);

}  // namespace maploc::kitti
