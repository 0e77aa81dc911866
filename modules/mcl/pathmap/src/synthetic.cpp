#include "maploc/mcl/pathmap/synthetic.hpp"

#include <cmath>
#include <random>

namespace maploc::pathmap {

SyntheticWorld MakeSyntheticWorld(const SyntheticParams& p) {
  SyntheticWorld w;
  std::mt19937_64 rng(p.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  // Dense centre-line by integrating the curvature kappa(s) = sin(2 pi s / period) / R.
  const double ds = 0.05;
  const size_t m = static_cast<size_t>(std::ceil(p.length_m / ds)) + 1;
  std::vector<SE2> line(m);
  for (size_t i = 1; i < m; ++i) {
    const double s = (static_cast<double>(i) - 0.5) * ds;
    const double kappa = p.curved ? std::sin(2.0 * M_PI * s / p.curve_period_m) / p.curve_radius_m : 0.0;
    const SE2& a = line[i - 1];
    const double th = a.theta + 0.5 * kappa * ds;
    line[i] = SE2(a.x + std::cos(th) * ds, a.y + std::sin(th) * ds, a.theta + kappa * ds);
  }
  auto at = [&](double s) {
    const size_t i = std::min(m - 1, static_cast<size_t>(std::max(0.0, std::round(s / ds))));
    return line[i];
  };
  const size_t nodes = static_cast<size_t>(std::floor(p.length_m / p.node_spacing_m)) + 1;
  for (size_t j = 0; j < nodes; ++j) {
    const SE2 q = at(static_cast<double>(j) * p.node_spacing_m);
    w.map.nodes.push_back({q.x, q.y, q.theta, j + 1 < nodes ? static_cast<int32_t>(j + 1) : -1});
  }
  std::vector<Eigen::Vector2d> true_features;
  if (p.feature_spacing_m > 0.0) {
    int side = 1;
    for (double s = 0.5 * p.feature_spacing_m; s < p.length_m; s += p.feature_spacing_m, side = -side) {
      const SE2 q = at(s);
      const Eigen::Vector2d f = q * Eigen::Vector2d(0.0, side * p.feature_offset_m);
      true_features.push_back(f);
      MapFeature mf;
      mf.p_map.x() = f.x() + p.feature_map_sigma_m * n01(rng);
      mf.p_map.y() = f.y() + p.feature_map_sigma_m * n01(rng);
      const double v = std::max(p.feature_map_sigma_m * p.feature_map_sigma_m, 1e-6);
      mf.cov_m2 = Eigen::Matrix2d::Identity() * v;
      mf.class_id = 2;
      mf.width_m = p.feature_width_m;
      w.map.features.push_back(mf);
    }
  }
  // Vehicle: along the path with a lateral offset (stay one step short of the path end).
  const size_t steps = static_cast<size_t>(std::floor((p.length_m - p.step_m) / p.step_m));
  for (size_t k = 0; k <= steps; ++k) {
    const SE2 q = at(static_cast<double>(k) * p.step_m);
    w.truth.push_back(q * SE2(0.0, p.lateral_offset_m, 0.0));
  }
  const double lv = std::max(p.landmark_sigma_m * p.landmark_sigma_m, 1e-6);
  for (size_t k = 0; k + 1 < w.truth.size(); ++k) {
    const SE2 d = Between(w.truth[k], w.truth[k + 1]);
    const double dist = std::hypot(d.x, d.y);
    const double st = p.odom_trans_sigma_per_m * dist;
    const double sh = p.odom_heading_sigma_deg_per_m * M_PI / 180.0 * dist;
    OdometryStep u;
    u.delta = SE2(d.x + st * n01(rng), d.y + st * n01(rng), d.theta + sh * n01(rng));
    u.cov = Eigen::Vector3d(st * st, st * st, sh * sh).asDiagonal();
    w.odometry.push_back(u);
    std::vector<LandmarkObs> obs;
    const SE2 inv = w.truth[k + 1].Inverse();
    for (const Eigen::Vector2d& f : true_features) {
      const Eigen::Vector2d b = inv * f;
      if (b.norm() > p.landmark_range_m) continue;
      LandmarkObs z;
      z.x_body_m = b.x() + p.landmark_sigma_m * n01(rng);
      z.y_body_m = b.y() + p.landmark_sigma_m * n01(rng);
      z.cov_body = Eigen::Matrix2d::Identity() * lv;
      z.class_id = 2;
      z.width_m = p.feature_width_m;
      obs.push_back(z);
    }
    w.landmarks.push_back(std::move(obs));
  }
  return w;
}

}  // namespace maploc::pathmap
