#pragma once
// Turns the VO stream (vo_delta_t: per-frame planar delta with covariance, and the integrated
// odometry pose) into the tracker's MotionInput for a scan's capture time: the vehicle pose
// interpolated at that time and the covariance of the motion since the previous scan.
//
// The message's integrated pose (odom_x, odom_y, odom_heading) is the authority for the pose,
// so a lost VO message costs no position; its relative covariance is recovered by scaling the
// next message's per-frame covariance to the interval it has to cover (random walk).
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "maploc/common/odometry.hpp"
#include "maploc/common/params.hpp"
#include "maploc/common/se2.hpp"
#include "maploc/landmarks/tracker.hpp"

namespace maploc::landmarks {

struct OdometryParams {
  int capacity = 256;                   // VO samples kept (25 s at 10 Hz) [-]
  int64_t max_extrapolation_us = 200000;  // a scan up to this much newer than the last VO uses
                                          // the last pose (held), beyond it: no motion [us]
  double lost_sigma_xy_m = 0.5;         // added per VO sample with STATUS_LOST (delta unknown) [m]
  double lost_sigma_heading_rad = 0.05;  // ... [rad]
  double max_abs_coordinate_m = 1e6;    // integrated poses beyond this are garbage [m]

  template <typename A>
  void Serialize(A* a) {
    using namespace params;
    a->Visit("capacity", &capacity, "-", "VO samples kept", Between(2, 100000));
    a->Visit("max_extrapolation_us", &max_extrapolation_us, "us",
             "a scan this much newer than the last VO holds the last pose", NonNegative());
    a->Visit("lost_sigma_xy_m", &lost_sigma_xy_m, "m", "std added per VO sample with STATUS_LOST", NonNegative());
    a->Visit("lost_sigma_heading_rad", &lost_sigma_heading_rad, "rad", "heading std added per lost VO sample",
             NonNegative());
    a->Visit("max_abs_coordinate_m", &max_abs_coordinate_m, "m", "integrated poses beyond this are garbage", Positive());
  }

  /// The ranges of Serialize; on failure a one-line reason naming the field.
  bool Validate(std::string* error) const;
};

struct OdometryCounters {
  int64_t samples = 0;
  int64_t invalid = 0;       // non-finite or absurd fields, negative variances
  int64_t out_of_order = 0;  // utime not newer than the last sample
  int64_t gaps = 0;          // prev_utime != last sample's utime (a VO message was lost)
  int64_t lost = 0;          // STATUS_LOST samples
  int64_t queries = 0;
  int64_t no_pose = 0;       // query before any VO, before the buffer, or too far after it
  int64_t extrapolated = 0;  // query newer than the last VO, within max_extrapolation_us
  int64_t reversed = 0;      // query older than the previous query
};

class OdometryBuffer {
 public:
  /// Throws maploc::Error when the parameters do not validate.
  explicit OdometryBuffer(const OdometryParams& params);

  /// Adds one VO sample (its motion, covariance and integrated pose; the first sample's motion
  /// also gives the pose at prev_utime); returns false (and counts why) when it is rejected.
  /// Never throws.
  bool Add(const OdometryIncrement& sample);

  /// Motion for a scan at `utime`: the pose at that time and the covariance of the relative
  /// motion since the previous successful query (zero for the first). Returns false when no
  /// pose is available; the previous query then stays the reference. Never throws.
  bool MotionAt(int64_t utime, MotionInput* out);

  const OdometryCounters& counters() const { return counters_; }
  bool empty() const { return size_ == 0; }
  int64_t newest_utime() const;

 private:
  struct Entry {
    int64_t utime = 0;
    SE2 T_odom_body;
    Eigen::Matrix3d cov_step = Eigen::Matrix3d::Zero();  // motion from the previous entry
  };
  const Entry& At(int i) const { return ring_[(head_ + i) % ring_.size()]; }
  /// Pose at time t inside [At(i).utime, At(i+1).utime] by linear interpolation of the motion.
  SE2 Interpolate(int i, int64_t t) const;

  OdometryParams params_;
  std::vector<Entry> ring_;
  int head_ = 0, size_ = 0;
  bool have_query_ = false;
  int64_t query_utime_ = 0;
  SE2 query_pose_;
  OdometryCounters counters_;
};

}  // namespace maploc::landmarks
