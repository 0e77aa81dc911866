#include "maploc/mcl/pathmap/measurement.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

namespace maploc::pathmap {
namespace {
constexpr double kRadToDeg = 180.0 / M_PI;
bool Fail(std::string* error, const std::string& msg) {
  if (error) *error = msg;
  return false;
}
}  // namespace

bool MeasurementParams::Validate(std::string* error) const {
  const std::string e = params::Check(*this);
  return e.empty() || Fail(error, "measurement " + e);
}

NodePoseModel MakeNodePoseModel(const Eigen::Matrix3d& cloud_cov_rad, const MeasurementParams& p) {
  // Paper B: the x-theta and y-theta elements of P_t are set to zero and theta is expressed in
  // degrees. We add the Path-Map pose covariance (node_sigma_*) so that a collapsed cloud does
  // not turn eq. 7 into a hard constraint.
  Eigen::Matrix2d pxy = cloud_cov_rad.topLeftCorner<2, 2>();
  double ptt = cloud_cov_rad(2, 2) * kRadToDeg * kRadToDeg;
  if (!pxy.allFinite() || !std::isfinite(ptt)) {
    pxy.setZero();
    ptt = 0.0;
  }
  pxy = 0.5 * (pxy + pxy.transpose());
  pxy += Eigen::Matrix2d::Identity() * (p.node_sigma_xy_m * p.node_sigma_xy_m);
  ptt = std::max(ptt, 0.0) + p.node_sigma_heading_deg * p.node_sigma_heading_deg;
  NodePoseModel m;
  m.information.setZero();
  m.information.topLeftCorner<2, 2>() = pxy.inverse();
  m.information(2, 2) = 1.0 / ptt;
  // A pose with no segment in range costs as much as the worst clamped error.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(m.information.topLeftCorner<2, 2>());
  const double lmax = es.eigenvalues().maxCoeff();
  m.max_cost = 0.5 * (p.distance_truncation_m * p.distance_truncation_m * lmax +
                      p.heading_truncation_deg * p.heading_truncation_deg * m.information(2, 2));
  return m;
}

double NodePoseLogLikelihood(const SE2& x, const PathMatch& match, const NodePoseModel& model,
                             const MeasurementParams& p) {
  if (!match.found) return -model.max_cost;
  double ex = match.foot_x - x.x, ey = match.foot_y - x.y;
  const double exy = std::hypot(ex, ey);
  if (exy > p.distance_truncation_m) {
    ex *= p.distance_truncation_m / exy;
    ey *= p.distance_truncation_m / exy;
  }
  const double et = std::clamp(WrapAngle(match.heading_rad - x.theta) * kRadToDeg,
                               -p.heading_truncation_deg, p.heading_truncation_deg);
  const Eigen::Matrix3d& I = model.information;
  const double cost = I(0, 0) * ex * ex + 2.0 * I(0, 1) * ex * ey + I(1, 1) * ey * ey + I(2, 2) * et * et;
  return -0.5 * cost;
}

double TrajectorySquaredDistanceSum(const SE2& x, const SE2* T_cur_k, const double* alpha, size_t n,
                                    const PathMapIndex& map, const MeasurementParams& p) {
  const double dmax = p.distance_truncation_m;
  const double c = std::cos(x.theta), s = std::sin(x.theta);
  double sum = 0.0;
  for (size_t k = 0; k < n; ++k) {
    const SE2& t = T_cur_k[k];
    // q = x * T_cur_k, written out (this is the inner loop of the filter).
    const double qx = x.x + c * t.x - s * t.y, qy = x.y + s * t.x + c * t.y;
    const PathMatch m = map.Nearest(qx, qy, x.theta + t.theta);
    const double d = m.found ? std::min(m.distance_m, dmax) : dmax;
    sum += alpha[k] * d * d;
  }
  return sum;
}

double DimensionWeight(const LandmarkObs& obs, const MapFeature& f, const MeasurementParams& p) {
  bool match = true;
  if (obs.class_id != 0 && f.class_id != 0 && obs.class_id != f.class_id) match = false;
  if (obs.width_m > 0.0 && f.width_m > 0.0 &&
      std::abs(obs.width_m - f.width_m) > std::max(p.width_tolerance_m, p.width_tolerance_rel * f.width_m))
    match = false;
  return match ? 1.0 : p.dimension_mismatch_weight;
}

void LandmarkScratch::Reserve(size_t num_landmarks, int knn) {
  candidates.reserve(num_landmarks * static_cast<size_t>(std::max(knn, 1)));
  landmark_used.reserve(num_landmarks);
  features_used.reserve(num_landmarks);
}

double LandmarkLogLikelihood(const SE2& x, const LandmarkObs* lms, size_t n, int32_t limit,
                             const PathMapIndex& map, const MeasurementParams& p, LandmarkScratch* sc,
                             size_t* num_associated, std::vector<Association>* accepted) {
  const double log_miss = p.LogMiss();
  sc->candidates.clear();
  const double c = std::cos(x.theta), s = std::sin(x.theta);
  int32_t idx[16];
  double d2e[16];
  const std::vector<MapFeature>& features = map.data().features;
  for (size_t i = 0; i < n; ++i) {
    const LandmarkObs& z = lms[i];
    const double mx = x.x + c * z.x_body_m - s * z.y_body_m, my = x.y + s * z.x_body_m + c * z.y_body_m;
    // Rotated observation covariance R Sigma_z R^T.
    const double a = z.cov_body(0, 0), b = z.cov_body(0, 1), d = z.cov_body(1, 1);
    const double rxx = c * c * a - 2 * c * s * b + s * s * d;
    const double rxy = c * s * (a - d) + (c * c - s * s) * b;
    const double ryy = s * s * a + 2 * c * s * b + c * c * d;
    const size_t k = map.NearestFeatures(mx, my, static_cast<size_t>(p.knn), idx, d2e);
    for (size_t j = 0; j < k; ++j) {
      const MapFeature& f = features[idx[j]];
      const double sxx = rxx + f.cov_m2(0, 0), sxy = rxy + f.cov_m2(0, 1), syy = ryy + f.cov_m2(1, 1);
      const double det = sxx * syy - sxy * sxy;
      if (!(det > 0.0)) continue;
      const double ex = mx - f.p_map.x(), ey = my - f.p_map.y();
      const double d2 = (syy * ex * ex - 2.0 * sxy * ex * ey + sxx * ey * ey) / det;
      if (!(d2 < p.gate_chi2)) continue;
      const double lw = std::log(DimensionWeight(z, f, p)) - 0.5 * d2;
      if (lw <= log_miss) continue;
      sc->candidates.push_back({static_cast<int32_t>(i), idx[j], d2, lw});
    }
  }
  // Greedy one-to-one in descending likelihood (paper B: keep only the landmarks that maximise
  // p(z | x, m), at most as many as the node has features).
  std::sort(sc->candidates.begin(), sc->candidates.end(),
            [](const Association& u, const Association& v) {
              return u.log_weight > v.log_weight ||
                     (u.log_weight == v.log_weight && (u.landmark < v.landmark ||
                                                       (u.landmark == v.landmark && u.feature < v.feature)));
            });
  sc->landmark_used.assign(n, 0);
  sc->features_used.clear();
  if (accepted) accepted->clear();
  double log_l = 0.0;
  size_t assoc = 0;
  for (const Association& a : sc->candidates) {
    if (static_cast<int32_t>(assoc) >= limit) break;
    if (sc->landmark_used[a.landmark]) continue;
    if (std::find(sc->features_used.begin(), sc->features_used.end(), a.feature) != sc->features_used.end())
      continue;
    sc->landmark_used[a.landmark] = 1;
    sc->features_used.push_back(a.feature);
    log_l += a.log_weight;
    ++assoc;
    if (accepted) accepted->push_back(a);
  }
  log_l += static_cast<double>(n - assoc) * log_miss;
  if (num_associated) *num_associated = assoc;
  return log_l;
}

}  // namespace maploc::pathmap
