#include "maploc/eval/trajectory.hpp"

#include <algorithm>
#include <cmath>

#include "maploc/common/error.hpp"

namespace maploc::eval {
namespace {
double AngleOf(const Eigen::Matrix3d& R) {
  const double c = std::clamp((R.trace() - 1.0) * 0.5, -1.0, 1.0);
  return std::acos(c);
}
}  // namespace

Eigen::Isometry3d FromKittiPose(const kitti::Pose34& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = p.leftCols<3>();
  T.translation() = p.col(3);
  return T;
}

Eigen::Isometry3d FromSE2(const SE2& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(p.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.x, p.y, 0.0);
  return T;
}

std::vector<double> PathLength(const Trajectory& t) {
  std::vector<double> d(t.size(), 0.0);
  for (size_t i = 1; i < t.size(); ++i) d[i] = d[i - 1] + (t[i].translation() - t[i - 1].translation()).norm();
  return d;
}

DriftReport EvaluateDrift(const Trajectory& est, const Trajectory& gt) {
  DriftReport r;
  if (est.size() != gt.size() || est.size() < 2) throw Error("EvaluateDrift: trajectories must have the same length >= 2");
  // Express both relative to their first frame so a constant offset of the ground truth drops out.
  const Eigen::Isometry3d e0 = est.front().inverse(), g0 = gt.front().inverse();
  const auto dist = PathLength(gt);
  r.path_length_m = dist.back();
  double next = 10.0;
  for (size_t i = 0; i < est.size(); ++i) {
    const Eigen::Isometry3d e = e0 * est[i], g = g0 * gt[i];
    const double err = (e.translation() - g.translation()).norm();
    if (dist[i] >= next) {
      r.per_10m.emplace_back(dist[i], 100.0 * err / dist[i]);
      while (next <= dist[i]) next += 10.0;
    }
    if (i + 1 == est.size()) {
      r.end_error_m = err;
      r.drift_pct = r.path_length_m > 0 ? 100.0 * err / r.path_length_m : 0.0;
      r.end_rotation_deg = AngleOf(e.linear().transpose() * g.linear()) * 180.0 / M_PI;
    }
  }
  return r;
}

SegmentErrors KittiSegmentErrors(const Trajectory& est, const Trajectory& gt) {
  SegmentErrors s;
  const auto dist = PathLength(gt);
  double t_sum = 0.0, r_sum = 0.0;
  for (size_t first = 0; first < gt.size(); first += 10) {
    for (int len = 100; len <= 800; len += 100) {
      size_t last = first;
      while (last < gt.size() && dist[last] <= dist[first] + len) ++last;
      if (last >= gt.size()) continue;
      const Eigen::Isometry3d d_gt = gt[first].inverse() * gt[last];
      const Eigen::Isometry3d d_est = est[first].inverse() * est[last];
      const Eigen::Isometry3d e = d_est.inverse() * d_gt;
      t_sum += e.translation().norm() / len;
      r_sum += AngleOf(e.linear()) / len;
      ++s.segments;
    }
  }
  if (s.segments > 0) {
    s.t_rel_pct = 100.0 * t_sum / s.segments;
    s.r_rel_deg_per_m = r_sum / s.segments * 180.0 / M_PI;
  }
  return s;
}

SegmentErrors KittiSegmentErrors(const std::vector<SE2>& est, const std::vector<SE2>& gt) {
  Trajectory e, g;
  for (const SE2& p : est) e.push_back(FromSE2(p));
  for (const SE2& p : gt) g.push_back(FromSE2(p));
  return KittiSegmentErrors(e, g);
}

}  // namespace maploc::eval
