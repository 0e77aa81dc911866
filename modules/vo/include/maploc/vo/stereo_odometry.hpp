#pragma once
// Frame-to-frame stereo visual odometry, leaner than LIBVISO2 (algorithms.md 2.1-2.3):
//  1. the previous frame's features (left/right positions and a triangulated 3-D point) are
//     tracked into the current left image with pyramidal Lucas-Kanade, seeded by the
//     constant-velocity prediction, and optionally checked forward-backward;
//  2. new FAST corners fill empty grid buckets (a bucketed, bounded feature set keeps the cost
//     flat and the geometry well spread, as LIBVISO2's 50 px buckets do);
//  3. every current feature is matched into the right image (Lucas-Kanade along the rectified
//     row, checked against the epipolar row and a positive disparity): together with step 1 this
//     closes the circle prev-left/right -> cur-left -> cur-right;
//  4. 3-point RANSAC + Gauss-Newton on the 4-D stereo reprojection error (stereo_pose.hpp),
//     adaptive iteration count, then refinement on the inliers.
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "maploc/vo/camera_model.hpp"
#include "maploc/vo/motion.hpp"
#include "maploc/vo/stereo_pose.hpp"

namespace maploc::vo {

struct StereoParams {
  // Features
  int bucket_px = 48;             // side of a feature bucket [px]
  int max_per_bucket = 3;         // features kept per bucket [-]
  int fast_threshold = 20;        // FAST intensity threshold [grey levels]
  bool detect_half_resolution = false;  // FAST on the half-resolution pyramid level (4x fewer pixels)
  int min_feature_distance_px = 8;  // minimum distance between features [px]
  int border_px = 10;             // no features this close to the image border [px]
  // Lucas-Kanade
  int klt_window = 9;            // window side [px] (odd)
  int klt_levels = 3;             // pyramid levels above the base for temporal tracking [-]
  int stereo_levels = 4;          // pyramid levels for the left-right match of new features (disparity up to ~150 px) [-]
  int tracked_stereo_levels = 1;  // the same for tracked features, whose disparity is predicted [-]
  int klt_iterations = 20;        // per level [-]
  double klt_eps = 0.03;          // convergence [px]
  double fb_threshold_px = 1.0;   // forward-backward check on temporal tracks [px]; <= 0 disables
  double stereo_row_tolerance_px = 1.0;  // |v_right - v_left| allowed [px]
  double min_disparity_px = 1.0;  // points farther than fx b / this are dropped [px]
  double max_disparity_px = 250.0;
  int fusion_frames = 1;          // a tracked feature's disparity is averaged over up to this many frames
                                  // (predicted through the estimated motion); 1 = no fusion [-]
  // Motion estimation
  int ransac_iterations = 200;    // upper bound; the adaptive bound (99.9 % confidence) usually stops earlier
  double inlier_threshold_px = 2.0;  // 4-D residual norm of an inlier [px] (LIBVISO2 default)
  // Observations of points with disparity d below this get weight (d / this)^2: beyond it the
  // relative depth error sigma_d / d exceeds 1 % at sigma_d = 0.3 px, and a small systematic
  // disparity error of far points (seen as a +0.6 % scale bias on KITTI 06) dominates [px]; 0 = off.
  double far_disparity_px = 30.0;
  bool reweighting = true;        // LIBVISO2 weight 1/(|u - cx|/cx + 0.05): trusts the image centre more
  int min_inliers = 12;           // fewer: lost [-]
  int degraded_inliers = 40;      // fewer: degraded [-]
  double degraded_rms_px = 1.0;   // larger inlier RMS: degraded [px]
  double pixel_sigma_floor_px = 0.3;  // lower bound of the residual sigma used in the covariance [px]
  unsigned seed = 42;             // RANSAC sampling (deterministic runs)

  bool Validate(std::string* error) const;
  /// Sets one field by name from text (for --set key=value and YAML); false with a message for
  /// an unknown key or a value that does not parse.
  bool Set(const std::string& key, const std::string& value, std::string* error);
};

/// CPU time of the calling thread spent in each phase of the last Process() call [ms].
struct StereoProfile {
  double pyramid_ms = 0, track_ms = 0, detect_ms = 0, stereo_ms = 0, estimate_ms = 0, total_ms = 0;
};

/// Appends FAST corners (strongest first) to *pts until every params.bucket_px bucket holds
/// params.max_per_bucket features, keeping min_feature_distance_px from all features.
/// When `half` (the image at half resolution) is given, corners are detected there.
void DetectBucketed(const cv::Mat& image, const StereoParams& params, std::vector<cv::Point2f>* pts,
                    const cv::Mat& half = cv::Mat());

/// 3-point RANSAC (hypotheses solved by Gauss-Newton from T_guess, which is also scored as a
/// hypothesis), adaptive iteration bound for 99.9 % confidence, then two rounds of refinement
/// and inlier re-selection. False when fewer than params.min_inliers remain or GN diverges.
bool EstimateMotionRansac(const CameraModel& cam, const std::vector<StereoObservation>& obs,
                          const Eigen::Isometry3d& T_guess, const StereoParams& params, std::mt19937* rng,
                          std::vector<int>* inliers, PoseSolverResult* result);

class StereoOdometry {
 public:
  /// Throws maploc::Error on an invalid camera or parameters.
  explicit StereoOdometry(const CameraModel& camera, const StereoParams& params = {});

  /// One rectified 8-bit grey stereo pair. Never throws: bad input (empty, wrong type or size,
  /// left/right swapped, no texture) gives a Motion with status lost and a reason.
  Motion Process(const cv::Mat& left, const cv::Mat& right, int64_t utime);

  /// Forgets the previous frame (the next Process() starts a new track).
  void Reset();

  const CameraModel& camera() const { return camera_; }
  const StereoParams& params() const { return params_; }
  const StereoProfile& profile() const { return profile_; }
  /// Current features (left image positions) with a 3-D point, for drawing.
  const std::vector<cv::Point2f>& features() const { return prev_left_; }

 private:

  CameraModel camera_;
  StereoParams params_;
  std::mt19937 rng_;
  StereoProfile profile_;

  bool have_prev_ = false;
  int64_t prev_utime_ = 0;
  std::vector<cv::Mat> prev_pyr_;          // left pyramid of the previous frame (with derivatives)
  std::vector<cv::Mat> cur_pyr_, right_pyr_;  // reused every frame (no reallocation at a fixed size)
  std::vector<cv::Point2f> prev_left_;     // features of the previous frame
  std::vector<Eigen::Vector3d> prev_X_;    // their 3-D points in the previous left camera frame
  std::vector<int> prev_count_;            // frames fused into each point's disparity
  Eigen::Isometry3d velocity_ = Eigen::Isometry3d::Identity();  // last T_prev_cur (prediction)
};

}  // namespace maploc::vo
