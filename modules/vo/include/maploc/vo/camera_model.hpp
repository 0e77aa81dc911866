#pragma once
// Rectified stereo pinhole camera: the only camera model the VO needs (input images are rectified,
// so both cameras share fx, fy, cx, cy and differ by a pure x translation of baseline_m).
#include <string>

#include "maploc/common/params.hpp"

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

  template <typename A>
  void Serialize(A* a) {
    a->Visit("fx", &fx, "px", "horizontal focal length", params::Positive());
    a->Visit("fy", &fy, "px", "vertical focal length", params::Positive());
    a->Visit("cx", &cx, "px", "principal point, column");
    a->Visit("cy", &cy, "px", "principal point, row");
    a->Visit("baseline_m", &baseline_m, "m", "right camera at +baseline_m along the left camera's x", params::Positive());
    a->Visit("width", &width, "px", "expected image width; 0 = from the first frame", params::NonNegative());
    a->Visit("height", &height, "px", "expected image height; 0 = from the first frame", params::NonNegative());
  }
};

/// From the P0/P1 rows of a KITTI calib.txt (maploc::kitti::ReadCalibration); width/height stay 0.
CameraModel CameraModelFromKitti(const std::string& calib_txt);

// A camera model file (YAML) is read outside the core: vo/node/camera_file.hpp.

}  // namespace maploc::vo
