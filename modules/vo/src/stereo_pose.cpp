#include "maploc/vo/stereo_pose.hpp"

#include <cmath>

#include <Eigen/Cholesky>

namespace maploc::vo {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& w) {
  const double theta = w.norm();
  if (theta < 1e-10) return Eigen::Matrix3d::Identity() + Skew(w);
  return Eigen::AngleAxisd(theta, w / theta).toRotationMatrix();
}

Eigen::Isometry3d Perturb(const Eigen::Isometry3d& T, const Vector6d& d) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = T.linear() * ExpSO3(d.tail<3>());
  out.translation() = T.translation() + d.head<3>();
  return out;
}

bool Triangulate(const CameraModel& cam, double u_left, double v, double u_right, double min_disparity_px,
                 Eigen::Vector3d* X) {
  const double d = u_left - u_right;
  if (!(d > min_disparity_px)) return false;
  const double Z = cam.fx * cam.baseline_m / d;
  *X = {(u_left - cam.cx) * Z / cam.fx, (v - cam.cy) * Z / cam.fy, Z};
  return true;
}

Eigen::Vector4d ProjectStereo(const CameraModel& cam, const Eigen::Vector3d& X) {
  const double iz = 1.0 / X.z();
  const double ul = cam.fx * X.x() * iz + cam.cx;
  const double v = cam.fy * X.y() * iz + cam.cy;
  return {ul, v, ul - cam.fx * cam.baseline_m * iz, v};
}

Eigen::Matrix<double, 4, 3> ProjectStereoJacobian(const CameraModel& cam, const Eigen::Vector3d& X) {
  const double iz = 1.0 / X.z(), iz2 = iz * iz;
  Eigen::Matrix<double, 4, 3> J;
  J << cam.fx * iz, 0, -cam.fx * X.x() * iz2,
       0, cam.fy * iz, -cam.fy * X.y() * iz2,
       cam.fx * iz, 0, -cam.fx * (X.x() - cam.baseline_m) * iz2,
       0, cam.fy * iz, -cam.fy * X.y() * iz2;
  return J;
}

Eigen::Vector4d PredictObservation(const CameraModel& cam, const Eigen::Isometry3d& T, const Eigen::Vector3d& X_prev) {
  return ProjectStereo(cam, T.linear().transpose() * (X_prev - T.translation()));
}

Eigen::Matrix<double, 4, 6> ObservationJacobian(const CameraModel& cam, const Eigen::Isometry3d& T,
                                                const Eigen::Vector3d& X_prev) {
  // X_cur(delta) = Exp(r)^T R^T (X_prev - t - delta_t)  =>  dX/d delta_t = -R^T, dX/dr = [X_cur]x.
  const Eigen::Matrix3d Rt = T.linear().transpose();
  const Eigen::Vector3d Xc = Rt * (X_prev - T.translation());
  Eigen::Matrix<double, 3, 6> dX;
  dX.leftCols<3>() = -Rt;
  dX.rightCols<3>() = Skew(Xc);
  return ProjectStereoJacobian(cam, Xc) * dX;
}

PoseSolverResult SolvePose(const CameraModel& cam, const std::vector<StereoObservation>& obs,
                           const std::vector<int>& idx, const Eigen::Isometry3d& T_init, int max_iterations,
                           double eps) {
  PoseSolverResult res;
  res.T_prev_cur = T_init;
  const int n = idx.empty() ? static_cast<int>(obs.size()) : static_cast<int>(idx.size());
  double chi2 = 0.0;
  auto accumulate = [&](const Eigen::Isometry3d& T, Matrix6d* H, Vector6d* g, double* sq, int* used) {
    H->setZero();
    g->setZero();
    *sq = 0.0;
    chi2 = 0.0;
    *used = 0;
    const Eigen::Matrix3d Rt = T.linear().transpose();
    for (int k = 0; k < n; ++k) {
      const auto& o = obs[idx.empty() ? k : idx[k]];
      const Eigen::Vector3d Xc = Rt * (o.X_prev - T.translation());
      if (Xc.z() < 0.1) continue;  // behind or at the camera: no valid projection
      const Eigen::Vector4d r = ProjectStereo(cam, Xc) - o.z;
      Eigen::Matrix<double, 3, 6> dX;
      dX.leftCols<3>() = -Rt;
      dX.rightCols<3>() = Skew(Xc);
      const Eigen::Matrix<double, 4, 6> J = ProjectStereoJacobian(cam, Xc) * dX;
      H->noalias() += o.weight * J.transpose() * J;
      g->noalias() += o.weight * J.transpose() * r;
      *sq += r.squaredNorm();
      chi2 += o.weight * r.squaredNorm();
      ++*used;
    }
  };
  Matrix6d H;
  Vector6d g;
  double sq = 0.0;
  int used = 0;
  for (int it = 0; it < max_iterations; ++it) {
    accumulate(res.T_prev_cur, &H, &g, &sq, &used);
    res.iterations = it + 1;
    if (used < 3) return res;  // 3 stereo points are the minimal set
    const Eigen::LDLT<Matrix6d> ldlt(H);
    if (ldlt.info() != Eigen::Success) return res;
    const Vector6d delta = ldlt.solve(-g);
    if (!delta.allFinite()) return res;
    res.T_prev_cur = Perturb(res.T_prev_cur, delta);
    if (delta.cwiseAbs().maxCoeff() < eps) {
      res.converged = true;
      break;
    }
  }
  accumulate(res.T_prev_cur, &H, &g, &sq, &used);
  res.used = used;
  res.information = H;
  res.chi2 = chi2;
  res.rms_px = used > 0 ? std::sqrt(sq / (4.0 * used)) : 0.0;
  return res;
}

}  // namespace maploc::vo
