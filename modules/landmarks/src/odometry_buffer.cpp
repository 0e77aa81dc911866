#include "maploc/landmarks/odometry_buffer.hpp"

#include <algorithm>
#include <cmath>

#include "maploc/common/error.hpp"
#include "maploc/landmarks/motion.hpp"

namespace maploc::landmarks {

bool OdometryParams::Validate(std::string* error) const {
  const std::string range = params::Check(*this);
  if (!range.empty() && error) *error = range;
  return range.empty();
}

OdometryBuffer::OdometryBuffer(const OdometryParams& params) : params_(params) {
  std::string why;
  if (!params_.Validate(&why)) throw Error("landmark odometry parameters: " + why);
  ring_.resize(static_cast<size_t>(params_.capacity));
}

int64_t OdometryBuffer::newest_utime() const { return size_ > 0 ? At(size_ - 1).utime : 0; }

bool OdometryBuffer::Add(const OdometryIncrement& s) {
  counters_.samples++;
  const SE2& T = s.T_odom_body;
  const bool finite = std::isfinite(T.x) && std::isfinite(T.y) && std::isfinite(T.theta) &&
                      s.cov.allFinite() && s.cov.diagonal().minCoeff() >= 0.0 &&
                      std::abs(T.x) < params_.max_abs_coordinate_m && std::abs(T.y) < params_.max_abs_coordinate_m;
  if (!finite) {
    counters_.invalid++;
    return false;
  }
  if (size_ > 0 && s.utime <= At(size_ - 1).utime) {
    counters_.out_of_order++;
    return false;
  }
  const SE2 delta = s.T_prev_cur();
  if (size_ == 0 && s.prev_utime < s.utime && std::isfinite(delta.x) && std::isfinite(delta.y) &&
      std::isfinite(delta.theta)) {
    // The first sample also tells where the previous frame was: a scan taken at that frame
    // (the first of a log) gets a pose instead of being dropped.
    Entry first;
    first.utime = s.prev_utime;
    first.T_odom_body = T * delta.Inverse();
    ring_[head_] = first;
    size_ = 1;
  }
  Entry e;
  e.utime = s.utime;
  e.T_odom_body = T;
  if (size_ > 0) {
    const int64_t last = At(size_ - 1).utime;
    Eigen::Matrix3d cov = 0.5 * (s.cov + s.cov.transpose());
    if (s.prev_utime != last) {
      // Lost message(s): the pose is still exact (integrated in the VO), the per-frame
      // covariance is scaled to the longer interval it now covers.
      counters_.gaps++;
      const int64_t frame = s.utime - s.prev_utime, covered = s.utime - last;
      if (frame > 0 && covered > frame) cov *= static_cast<double>(covered) / static_cast<double>(frame);
    }
    if (s.lost()) {
      counters_.lost++;
      cov.diagonal() += Eigen::Vector3d(params_.lost_sigma_xy_m * params_.lost_sigma_xy_m,
                                        params_.lost_sigma_xy_m * params_.lost_sigma_xy_m,
                                        params_.lost_sigma_heading_rad * params_.lost_sigma_heading_rad);
    }
    e.cov_step = cov;
  }
  if (size_ == static_cast<int>(ring_.size())) {  // full: drop the oldest
    head_ = (head_ + 1) % static_cast<int>(ring_.size());
    --size_;
  }
  ring_[(head_ + size_) % ring_.size()] = e;
  ++size_;
  return true;
}

SE2 OdometryBuffer::Interpolate(int i, int64_t t) const {
  const Entry& a = At(i);
  if (t <= a.utime || i + 1 >= size_) return a.T_odom_body;
  const Entry& b = At(i + 1);
  if (t >= b.utime) return b.T_odom_body;
  const double f = static_cast<double>(t - a.utime) / static_cast<double>(b.utime - a.utime);
  const SE2 d = Between(a.T_odom_body, b.T_odom_body);
  return a.T_odom_body * SE2(f * d.x, f * d.y, f * d.theta);
}

bool OdometryBuffer::MotionAt(int64_t utime, MotionInput* out) {
  counters_.queries++;
  if (size_ == 0 || utime < At(0).utime || utime > At(size_ - 1).utime + params_.max_extrapolation_us) {
    counters_.no_pose++;
    return false;
  }
  if (have_query_ && utime < query_utime_) {
    counters_.reversed++;
    return false;
  }
  const int64_t newest = At(size_ - 1).utime;
  int bracket = size_ - 1;  // entry at or before utime
  while (bracket > 0 && At(bracket).utime > utime) --bracket;
  const SE2 pose = Interpolate(bracket, utime);
  if (utime > newest) counters_.extrapolated++;  // pose held at the newest sample

  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  if (have_query_) {
    // Compound the per-sample motions between the previous query and now, each scaled by the
    // fraction of its interval that lies inside (query_utime_, utime] (random walk in time).
    const int64_t t0 = query_utime_, t1 = std::min(utime, newest);
    SE2 T_0_cur;  // relative pose from the previous query's pose
    for (int k = 1; k < size_; ++k) {
      const int64_t u0 = At(k - 1).utime, u1 = At(k).utime;
      const int64_t lo = std::max(u0, t0), hi = std::min(u1, t1);
      if (hi <= lo) continue;
      const double f = static_cast<double>(hi - lo) / static_cast<double>(u1 - u0);
      const SE2 p_lo = Interpolate(k - 1, lo), p_hi = Interpolate(k - 1, hi);
      const SE2 T_0_lo = Between(query_pose_, p_lo);
      Compound(T_0_lo, cov, Between(p_lo, p_hi), f * At(k).cov_step, &T_0_cur, &cov);
    }
  }
  out->T_odom_body = pose;
  out->cov_rel = cov;
  have_query_ = true;
  query_utime_ = utime;
  query_pose_ = pose;
  // Keep the entry at or before this query (the next interval starts inside it).
  while (size_ >= 2 && At(1).utime <= utime) {
    head_ = (head_ + 1) % static_cast<int>(ring_.size());
    --size_;
  }
  return true;
}

}  // namespace maploc::landmarks
