#pragma once
// Rectified stereo pinhole camera: the only camera model the VO needs (input images are rectified,
// so both cameras share fx, fy, cx, cy and differ by a pure x translation of baseline_m).
#include <string>

namespace maploc::vo {

struct CameraModel {
  double fx = 0.0, fy = 0.0;  // focal lengths [px]
  double cx = 0.0, cy = 0.0;  // principal point [px]
  double baseline_m = 0.0;    // right camera sits at +baseline_m along the left camera's x [m]
  int width = 0;              // expected image size [px]; 0 = take it from the first frame
  int height = 0;

  /// True when the focal lengths and baseline are positive and finite.
  bool Validate(std::string* error) const;
  /// The same camera for images resized to width x height (intrinsics scale, baseline does not).
  CameraModel Resized(int new_width, int new_height) const;
};

/// From the P0/P1 rows of a KITTI calib.txt (maploc::kitti::ReadCalibration); width/height stay 0.
CameraModel CameraModelFromKitti(const std::string& calib_txt);

/// From a YAML file with keys fx, fy, cx, cy, baseline_m and optionally width, height, either at
/// the top level or under a `camera:` map. Unknown keys and missing or non-numeric values throw
/// maploc::Error naming the file and the key.
CameraModel CameraModelFromYaml(const std::string& yaml_path);

}  // namespace maploc::vo
