#include "maploc/mcl/trajectory_window.hpp"

#include <algorithm>
#include <cmath>

#include "maploc/common/se2.hpp"

namespace maploc::mcl {

void TrajectoryWindow::Clear() {
  points_.clear();
  anchors_.clear();
  points_.push_back({odo_x_, odo_y_, odo_h_, travel_m_});
  since_point_m_ = since_update_m_ = window_m_ = 0.0;
  dirty_ = true;
}

void TrajectoryWindow::KeepLast(double length_m) {
  size_t drop = 0;
  while (drop + 1 < points_.size() && travel_m_ - points_[drop].travel_m > length_m) ++drop;
  if (drop > 0) points_.erase(points_.begin(), points_.begin() + drop);
  const double oldest_m = points_.empty() ? travel_m_ : points_.front().travel_m;
  size_t old = 0;
  while (old < anchors_.size() && anchors_[old].travel_m < oldest_m) ++old;
  if (old > 0) anchors_.erase(anchors_.begin(), anchors_.begin() + old);
  window_m_ = points_.empty() ? 0.0 : travel_m_ - points_.front().travel_m;
  dirty_ = true;
}

void TrajectoryWindow::Append(double dx, double dy, double dheading, double scale) {
  const double c = std::cos(odo_h_), s = std::sin(odo_h_);
  odo_x_ += c * dx - s * dy;
  odo_y_ += s * dx + c * dy;
  odo_h_ = WrapAngle(odo_h_ + dheading);
  const double step_m = std::hypot(dx, dy) * scale;
  travel_m_ += step_m;
  since_point_m_ += step_m;
  since_update_m_ += step_m;
  if (since_point_m_ >= settings_.spacing_m) {
    points_.push_back({odo_x_, odo_y_, odo_h_, travel_m_});
    since_point_m_ = 0;
    Trim();
  }
  dirty_ = true;
}

void TrajectoryWindow::Trim() {
  // Drop the oldest points beyond the point cap and the window length (measured on the points'
  // own travel stamps, so the window keeps its length whatever the point spacing).
  const size_t cap = settings_.max_points;
  const double keep_m = settings_.length_m + std::max(settings_.far_length_m, 0.0);
  size_t drop = points_.size() > cap ? points_.size() - cap : 0;
  while (drop + 1 < points_.size() && travel_m_ - points_[drop].travel_m > keep_m) ++drop;
  if (drop > 0) points_.erase(points_.begin(), points_.begin() + drop);
  if (settings_.far_length_m > 0 && points_.size() > 2) {
    // Far part (older than length_m): a point stays only if it lies far_spacing_m past the
    // previous kept one. The near points age into it one by one, so each pass drops at most the
    // point that just aged in; the in-place compaction never allocates.
    size_t out = 1;
    for (size_t k = 1; k < points_.size(); ++k) {
      const bool far = travel_m_ - points_[k].travel_m > settings_.length_m;
      if (far && points_[k].travel_m - points_[out - 1].travel_m < settings_.far_spacing_m) continue;
      points_[out++] = points_[k];
    }
    points_.resize(out);
  }
  window_m_ = travel_m_ - points_.front().travel_m;
  // Anchors older than the window leave it with their trajectory points.
  size_t old = 0;
  const double oldest_m = points_.empty() ? travel_m_ : points_.front().travel_m;
  while (old < anchors_.size() && anchors_[old].travel_m < oldest_m) ++old;
  if (old > 0) anchors_.erase(anchors_.begin(), anchors_.begin() + old);
}

bool TrajectoryWindow::AddAnchor(double x_m, double y_m, int spacing_class) {
  double& last_m = last_anchor_m_[spacing_class == 0 ? 0 : 1];
  if (!anchors_.empty() && travel_m_ - last_m < settings_.anchor_spacing_m) return false;
  last_m = travel_m_;
  if (anchors_.size() >= settings_.max_anchors) anchors_.erase(anchors_.begin());
  anchors_.push_back({odo_x_, odo_y_, x_m, y_m, travel_m_});
  dirty_ = true;
  return true;
}

void TrajectoryWindow::SetBody(const std::vector<Eigen::Vector2f>& q) {
  qx_.resize(q.size());
  qy_.resize(q.size());
  for (size_t k = 0; k < q.size(); ++k) { qx_[k] = q[k].x(); qy_[k] = q[k].y(); }
  jx_.assign(q.size(), 0.0f);  // a given window is rigid
  jy_.assign(q.size(), 0.0f);
  dirty_ = false;
}

void TrajectoryWindow::Rebuild(double scale) {
  // q_k = R(-h) (p_k - p_cur): the window in the current body frame, plus the current pose.
  const double c = std::cos(odo_h_), s = std::sin(odo_h_);
  qx_.resize(points_.size() + 1);
  qy_.resize(points_.size() + 1);
  // Lane offset in VO units (the window is scaled by the particle's scale later).
  const double off = settings_.lane_offset_m / std::max(scale, 1e-6);
  for (size_t k = 0; k < points_.size(); ++k) {
    const double hk = points_[k].h;
    const double ex = points_[k].x - off * std::sin(hk) - odo_x_;
    const double ey = points_[k].y + off * std::cos(hk) - odo_y_;
    qx_[k] = static_cast<float>(c * ex + s * ey);
    qy_[k] = static_cast<float>(-s * ex + c * ey);
  }
  qx_.back() = 0.0f;
  qy_.back() = static_cast<float>(off);
  // J_k = d q_k / d beta: walk back from the vehicle; segment v_j (towards the older point) at
  // distance l_j (its midpoint, metres) turns by beta l_j, so q_k moves by sum l_j perp(v_j).
  const size_t K = points_.size();
  jx_.assign(K + 1, 0.0f);
  jy_.assign(K + 1, 0.0f);
  {
    double prev_x = 0, prev_y = 0, l = 0, jx = 0, jy = 0;
    for (size_t kk = K; kk-- > 0;) {
      const double ex = points_[kk].x - odo_x_, ey = points_[kk].y - odo_y_;
      const double rx = c * ex + s * ey, ry = -s * ex + c * ey;
      const double vx = rx - prev_x, vy = ry - prev_y;
      const double seg = std::hypot(vx, vy) * scale;
      const double lm = l + 0.5 * seg;
      jx += lm * -vy;
      jy += lm * vx;
      l += seg;
      jx_[kk] = static_cast<float>(jx);
      jy_[kk] = static_cast<float>(jy);
      prev_x = rx;
      prev_y = ry;
    }
  }
  ax_.resize(anchors_.size());
  ay_.resize(anchors_.size());
  ajx_.resize(anchors_.size());
  ajy_.resize(anchors_.size());
  for (size_t m = 0; m < anchors_.size(); ++m) {
    const double ex = anchors_[m].odo_x - odo_x_, ey = anchors_[m].odo_y - odo_y_;
    ax_[m] = static_cast<float>(c * ex + s * ey);
    ay_[m] = static_cast<float>(-s * ex + c * ey);
    // J of the window point recorded closest after the anchor (points are ~1 m apart).
    const auto it = std::lower_bound(points_.begin(), points_.end(), anchors_[m].travel_m,
                                     [](const OdoPoint& p, double t) { return p.travel_m < t; });
    const size_t k = static_cast<size_t>(it - points_.begin());
    ajx_[m] = jx_[std::min(k, K)];
    ajy_[m] = jy_[std::min(k, K)];
  }
  dirty_ = false;
}

}  // namespace maploc::mcl
