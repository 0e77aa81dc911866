#pragma once
// Monocular VO (algorithms.md 2.4, after VISO2-M): LK tracks on the left camera, the essential
// matrix by 5-point RANSAC (OpenCV) with the chirality test, a unit-norm translation, and
// optionally the metric scale from the ground plane: the tracked points are triangulated with
// the unit baseline, those below the horizon vote (Gaussian kernel) for the camera height d*
// above the road in those units, and scale = camera_height_m / d* [m per unit].
// Paper A resolves the remaining scale in the MCL (Gaussian-Gaussian scale model, eqs. 6-8).
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "maploc/vo/camera_model.hpp"
#include "maploc/vo/motion.hpp"
#include "maploc/vo/stereo_odometry.hpp"

namespace maploc::vo {

struct MonoParams {
  StereoParams tracking;            // bucketing, FAST and LK fields are used (not the stereo ones)
  double ransac_threshold_px = 1.0;  // epipolar (Sampson) distance of an inlier [px]
  double ransac_confidence = 0.999;  // [-]
  double min_parallax_px = 2.0;     // median image motion below which the direction is unreliable [px]
  int min_inliers = 30;             // fewer: lost [-]
  int degraded_inliers = 80;        // fewer: degraded [-]
  double camera_height_m = 0.0;     // camera above the road [m]; <= 0 disables the ground scale
  double camera_pitch_rad = 0.0;    // camera pitch, negative = looking down [rad]
  int min_ground_points = 15;       // ground points needed for a scale estimate [-]
  bool fit_ground_plane = true;     // RANSAC plane fit (pitch and roll estimated) instead of the
                                    // fixed-pitch height vote; the vote is the fallback

  bool Validate(std::string* error) const;

  template <typename A>
  void Serialize(A* a) {
    using params::AtLeast;
    using params::NonNegative;
    using params::Positive;
    a->VisitStruct("tracking", &tracking, "bucketing, FAST and Lucas-Kanade settings (the stereo ones are unused)");
    a->Visit("ransac_threshold_px", &ransac_threshold_px, "px", "epipolar (Sampson) distance of an inlier", Positive());
    a->Visit("ransac_confidence", &ransac_confidence, "-", "RANSAC confidence of the essential matrix",
             params::Range{0.0, 1.0, true, true});
    a->Visit("min_parallax_px", &min_parallax_px, "px", "median image motion below which the direction is unreliable",
             NonNegative());
    a->Visit("min_inliers", &min_inliers, "-", "fewer inliers: lost", AtLeast(8));
    a->Visit("degraded_inliers", &degraded_inliers, "-", "fewer inliers: degraded", NonNegative());
    a->Visit("camera_height_m", &camera_height_m, "m", "camera above the road; <= 0 disables the ground scale");
    a->Visit("camera_pitch_rad", &camera_pitch_rad, "rad", "camera pitch, negative = looking down");
    a->Visit("min_ground_points", &min_ground_points, "-", "ground points needed for a scale estimate", AtLeast(1));
    a->Visit("fit_ground_plane", &fit_ground_plane, "-",
             "RANSAC plane fit (pitch and roll) instead of the fixed-pitch height vote");
  }
};

/// The ground-plane height vote (VISO2-M): given 3-D points (camera frame, y down) returns d* >
/// 0 maximising sum_j exp(-(d_j - d_i)^2 / (2 sigma^2)), sigma = median/50, among the points
/// d_i = n^T (y_i, z_i) > median/100 with n = (cos(-pitch), sin(-pitch)); 0 when none qualify.
double GroundHeightVote(const std::vector<cv::Point3d>& points, double pitch_rad);

/// Ground plane by 3-point RANSAC among points (camera frame, y down) whose plane normal is within
/// 20 deg of the camera's y axis, refined by least squares on the inliers (gate: 5 % of the median
/// height). Returns the camera's distance to the plane (> 0), or 0 when no plane is supported by
/// at least half of the points.
double GroundPlaneDistance(const std::vector<cv::Point3d>& points, unsigned seed = 1);

class MonoOdometry {
 public:
  MonoOdometry(const CameraModel& camera, const MonoParams& params = {});
  /// One rectified 8-bit grey image. Never throws. Motion::T_prev_cur has a unit translation;
  /// Motion::ground_scale > 0 when the ground plane gave a scale [m per unit].
  Motion Process(const cv::Mat& image, int64_t utime);
  void Reset();

 private:
  CameraModel camera_;
  MonoParams params_;
  bool have_prev_ = false;
  int64_t prev_utime_ = 0;
  std::vector<cv::Mat> prev_pyr_;
  std::vector<cv::Point2f> prev_pts_;
};

}  // namespace maploc::vo
