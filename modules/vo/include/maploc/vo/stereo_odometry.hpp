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
#include <cstddef>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "maploc/common/params.hpp"
#include "maploc/vo/klt.hpp"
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
  int klt_window = 9;             // window side [px] (odd, at most 31)
  int klt_levels = 3;             // pyramid levels above the base for temporal tracking [-]
  int stereo_levels = 4;          // pyramid levels for the left-right match of new features (disparity up to ~150 px) [-]
  int tracked_stereo_levels = 1;  // the same for tracked features, whose disparity is predicted [-]
  int klt_iterations = 20;        // at the finest level; half on the coarser ones [-]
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

  /// Cross-field conditions (odd LK window, disparity interval) beyond the ranges of Serialize.
  bool Validate(std::string* error) const;

  template <typename A>
  void Serialize(A* a) {
    using params::AtLeast;
    using params::Between;
    using params::NonNegative;
    using params::Positive;
    a->Visit("bucket_px", &bucket_px, "px", "side of a feature bucket", AtLeast(8));
    a->Visit("max_per_bucket", &max_per_bucket, "-", "features kept per bucket", AtLeast(1));
    a->Visit("fast_threshold", &fast_threshold, "grey levels", "FAST intensity threshold", NonNegative());
    a->Visit("detect_half_resolution", &detect_half_resolution, "-",
             "FAST on the half-resolution pyramid level (4x fewer pixels)");
    a->Visit("min_feature_distance_px", &min_feature_distance_px, "px", "minimum distance between features",
             NonNegative());
    a->Visit("border_px", &border_px, "px", "no features this close to the image border", NonNegative());
    a->Visit("klt_window", &klt_window, "px", "Lucas-Kanade window side (odd)", Between(5, 31));
    a->Visit("klt_levels", &klt_levels, "-", "pyramid levels above the base for temporal tracking", Between(0, 6));
    a->Visit("stereo_levels", &stereo_levels, "-", "pyramid levels for the left-right match of new features",
             Between(0, 6));
    a->Visit("tracked_stereo_levels", &tracked_stereo_levels, "-",
             "pyramid levels for the left-right match of tracked features", Between(0, 6));
    a->Visit("klt_iterations", &klt_iterations, "-", "Lucas-Kanade iterations at the finest level (half on coarser ones)",
             AtLeast(1));
    a->Visit("klt_eps", &klt_eps, "px", "Lucas-Kanade convergence", NonNegative());
    a->Visit("fb_threshold_px", &fb_threshold_px, "px", "forward-backward check on temporal tracks; <= 0 disables");
    a->Visit("stereo_row_tolerance_px", &stereo_row_tolerance_px, "px", "|v_right - v_left| allowed", NonNegative());
    a->Visit("min_disparity_px", &min_disparity_px, "px", "points farther than fx b / this are dropped", Positive());
    a->Visit("max_disparity_px", &max_disparity_px, "px", "larger disparities are rejected", Positive());
    a->Visit("fusion_frames", &fusion_frames, "-", "frames a tracked feature's disparity is averaged over; 1 = off",
             AtLeast(1));
    a->Visit("ransac_iterations", &ransac_iterations, "-", "RANSAC upper bound (the adaptive bound stops earlier)",
             AtLeast(1));
    a->Visit("inlier_threshold_px", &inlier_threshold_px, "px", "4-D residual norm of an inlier", Positive());
    a->Visit("far_disparity_px", &far_disparity_px, "px", "weight (d / this)^2 below this disparity; 0 = off",
             NonNegative());
    a->Visit("reweighting", &reweighting, "-", "LIBVISO2 weight 1/(|u - cx|/cx + 0.05)");
    a->Visit("min_inliers", &min_inliers, "-", "fewer inliers: lost", AtLeast(3));
    a->Visit("degraded_inliers", &degraded_inliers, "-", "fewer inliers: degraded", NonNegative());
    a->Visit("degraded_rms_px", &degraded_rms_px, "px", "larger inlier RMS: degraded", NonNegative());
    a->Visit("pixel_sigma_floor_px", &pixel_sigma_floor_px, "px", "floor of the residual sigma of the covariance",
             NonNegative());
    a->Visit("seed", &seed, "-", "RANSAC sampling seed (deterministic runs)");
  }
};

/// CPU time of the calling thread spent in each phase of the last Process() call [ms].
struct StereoProfile {
  double pyramid_ms = 0, track_ms = 0, detect_ms = 0, stereo_ms = 0, estimate_ms = 0, total_ms = 0;
};

/// Appends FAST-9 corners (strongest first) to *pts until every params.bucket_px bucket holds
/// params.max_per_bucket features, keeping min_feature_distance_px from all features; only the
/// buckets that still need features are searched. When `half` (the image at half resolution) is
/// given, corners are detected there. Keeps its buffers: after the first call at an image size,
/// Detect allocates only if *pts must grow beyond its capacity.
class BucketedDetector {
 public:
  void Detect(const cv::Mat& image, const StereoParams& params, std::vector<cv::Point2f>* pts,
              const cv::Mat& half = cv::Mat());

 private:
  struct Corner {
    int score, bucket;
    int x, y;        // in the detection image
    cv::Point2f pt;  // full resolution
    int order = 0;   // scan order among the band's corners (ties)
  };
  /// Features per bucket and occupancy of the given features.
  void CountExisting(const std::vector<cv::Point2f>& pts);
  /// Scores (into score_) and corners (into corners_) of bucket row `by` in the detection image.
  void ScanBand(const cv::Mat& img, const cv::Size& full, int by, bool use_half, const StereoParams& p,
                const std::ptrdiff_t* off);
  /// Keeps the corners whose score beats all 8 neighbours.
  void SuppressNonMaxima();
  /// Adds the band's corners, strongest first per bucket, where bucket and distance allow.
  void InsertBand(int max_per_bucket, std::vector<cv::Point2f>* pts);

  int bucket_ = 0, cell_ = 1, occ_cols_ = 0, occ_rows_ = 0;
  cv::Size grid_;               // buckets
  std::vector<int> count_;      // features per bucket
  std::vector<uint8_t> occ_;    // occupancy grid at the minimum feature distance
  cv::Mat score_;               // FAST scores (saturated at 255) of the scanned pixels, else 0
  std::vector<Corner> corners_;  // the corners of one band of buckets
};

/// BucketedDetector::Detect with a detector of its own (allocates).
void DetectBucketed(const cv::Mat& image, const StereoParams& params, std::vector<cv::Point2f>* pts,
                    const cv::Mat& half = cv::Mat());

/// Buffers of EstimateMotionRansac, reused across calls.
struct RansacWorkspace {
  std::vector<int> best, cur, sample;
  void Reserve(size_t n) {
    best.reserve(n);
    cur.reserve(n);
    sample.reserve(3);
  }
};

/// 3-point RANSAC (hypotheses solved by Gauss-Newton from T_guess, which is also scored as a
/// hypothesis), adaptive iteration bound for 99.9 % confidence, then two rounds of refinement
/// and inlier re-selection. False when fewer than params.min_inliers remain or GN diverges.
/// *inliers receives the inlier indices. With a workspace reserved for obs.size() entries (and
/// *inliers as well) it does not allocate; without one it uses a local one.
bool EstimateMotionRansac(const CameraModel& cam, const std::vector<StereoObservation>& obs,
                          const Eigen::Isometry3d& T_guess, const StereoParams& params, std::mt19937* rng,
                          std::vector<int>* inliers, PoseSolverResult* result, RansacWorkspace* workspace = nullptr);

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
  // The features of the current frame on their way through one Process() call. Members, so
  // their capacity (reserved once for the largest feature set) is reused every frame.
  struct Candidates {  // after tracking and detection
    std::vector<cv::Point2f> left, guess_right;
    std::vector<int> track_of;  // index into prev_* for tracked features, -1 for new ones
    size_t tracked = 0;         // the first `tracked` entries are tracked, the rest new
  };
  struct StereoMatches {  // after the left-right match: features with a 3-D point
    std::vector<cv::Point2f> left, right;
    std::vector<Eigen::Vector3d> X;
    std::vector<int> track;              // index into prev_*, -1 for a new feature
    std::vector<StereoObservation> obs;  // circular matches of tracked features
    std::vector<int> obs_next;           // index into left/right/X of each observation
    std::vector<double> flow;            // image motion of each observation [px]
  };

  /// Empty when the pair can be processed, else why not (also sets the size of a 0x0 camera).
  const char* CheckInput(const cv::Mat& left, const cv::Mat& right);
  /// Reserves every per-frame buffer for max_features_ (once per image size).
  void Reserve();
  /// 1. prev-left -> cur-left, seeded by the constant-velocity prediction, forward-backward checked.
  void TrackPrevious();
  /// 3. left -> right along the rectified row, triangulation and the circular observations.
  void MatchStereo();
  /// 4. RANSAC motion, covariance and status into *m; marks the outlier tracks in drop_. Returns
  /// why the motion is lost, or nullptr.
  const char* EstimateMotion(Motion* m);
  /// Disparity fusion of the surviving tracks through the motion T (fusion_frames > 1).
  void FuseDisparities(const Eigen::Isometry3d& T);
  /// The matched features, minus the dropped ones, become the previous frame of the next call.
  void KeepTracks();

  CameraModel camera_;
  StereoParams params_;
  LkOptions lk_;
  std::mt19937 rng_;
  StereoProfile profile_;

  bool have_prev_ = false;
  int64_t prev_utime_ = 0;
  // Pyramids of the previous and current left and the current right image (buffers reused).
  Pyramid prev_pyr_, cur_pyr_, right_pyr_;
  BucketedDetector detector_;
  std::vector<cv::Point2f> prev_left_;     // features of the previous frame
  std::vector<Eigen::Vector3d> prev_X_;    // their 3-D points in the previous left camera frame
  std::vector<int> prev_count_;            // frames fused into each point's disparity
  Eigen::Isometry3d velocity_ = Eigen::Isometry3d::Identity();  // last T_prev_cur (prediction)

  // Per-frame buffers, sized by Reserve(): at most max_features_ features exist in a frame (the
  // kept tracks are capped at one full grid, the new features fill at most one more).
  size_t max_features_ = 0;
  cv::Size reserved_size_;
  Candidates cand_;
  StereoMatches match_;
  RansacWorkspace ransac_;
  std::vector<int> inliers_, count_;
  std::vector<uint8_t> status_, status_back_, drop_, is_inlier_;
  std::vector<cv::Point2f> pred_, pred_right_, back_;
  std::vector<double> flow_sorted_;
};

}  // namespace maploc::vo
