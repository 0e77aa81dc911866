#include "maploc/vo/mono_odometry.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Eigenvalues>
#include <opencv2/calib3d.hpp>
#include <opencv2/video/tracking.hpp>

#include "maploc/common/error.hpp"

namespace maploc::vo {

bool MonoParams::Validate(std::string* error) const {
  if (!tracking.Validate(error)) return false;
  auto fail = [&](const char* m) {
    if (error) *error = m;
    return false;
  };
  if (!(ransac_threshold_px > 0)) return fail("ransac_threshold_px must be > 0");
  if (!(ransac_confidence > 0 && ransac_confidence < 1)) return fail("ransac_confidence must be in (0, 1)");
  if (min_inliers < 8) return fail("min_inliers must be >= 8");
  return true;
}

double GroundHeightVote(const std::vector<cv::Point3d>& points, double pitch_rad) {
  const double ny = std::cos(-pitch_rad), nz = std::sin(-pitch_rad);
  std::vector<double> d;
  for (const auto& p : points) d.push_back(ny * p.y + nz * p.z);
  if (d.empty()) return 0.0;
  std::vector<double> sorted = d;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  if (!(median > 0)) return 0.0;
  const double sigma = median / 50.0, inv2s2 = 1.0 / (2 * sigma * sigma);
  double best = 0.0, best_score = -1.0;
  for (double di : d) {
    if (di <= median / 100.0) continue;
    double score = 0.0;
    for (double dj : d) score += std::exp(-(dj - di) * (dj - di) * inv2s2);
    if (score > best_score) {
      best_score = score;
      best = di;
    }
  }
  return best;
}

double GroundPlaneDistance(const std::vector<cv::Point3d>& points, unsigned seed) {
  const int n = static_cast<int>(points.size());
  if (n < 3) return 0.0;
  std::vector<double> ys;
  for (const auto& p : points) ys.push_back(p.y);
  std::nth_element(ys.begin(), ys.begin() + n / 2, ys.end());
  const double gate = 0.05 * std::abs(ys[n / 2]) + 1e-9;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> pick(0, n - 1);
  auto to_e = [](const cv::Point3d& p) { return Eigen::Vector3d(p.x, p.y, p.z); };
  std::vector<int> best, cur;
  for (int it = 0; it < 200; ++it) {
    const int a = pick(rng), b = pick(rng), c = pick(rng);
    if (a == b || b == c || a == c) continue;
    Eigen::Vector3d nrm = (to_e(points[b]) - to_e(points[a])).cross(to_e(points[c]) - to_e(points[a]));
    if (nrm.norm() < 1e-12) continue;
    nrm.normalize();
    if (std::abs(nrm.y()) < std::cos(20.0 * M_PI / 180)) continue;  // not a road-like plane
    const double d = nrm.dot(to_e(points[a]));
    cur.clear();
    for (int i = 0; i < n; ++i)
      if (std::abs(nrm.dot(to_e(points[i])) - d) < gate) cur.push_back(i);
    if (cur.size() > best.size()) best.swap(cur);
  }
  if (static_cast<int>(best.size()) < std::max(3, n / 2)) return 0.0;
  // Least squares: the normal is the smallest eigenvector of the inliers' scatter.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i : best) mean += to_e(points[i]);
  mean /= best.size();
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (int i : best) {
    const Eigen::Vector3d q = to_e(points[i]) - mean;
    S += q * q.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S);
  const Eigen::Vector3d nrm = es.eigenvectors().col(0);
  return std::abs(nrm.dot(mean));
}

MonoOdometry::MonoOdometry(const CameraModel& camera, const MonoParams& params) : camera_(camera), params_(params) {
  std::string err;
  CameraModel c = camera_;
  if (!(c.baseline_m > 0)) c.baseline_m = 1.0;  // a mono camera needs no baseline
  if (!c.Validate(&err)) throw Error("vo camera model: " + err);
  if (!params_.Validate(&err)) throw Error("vo mono params: " + err);
}

void MonoOdometry::Reset() {
  have_prev_ = false;
  prev_pyr_.clear();
  prev_pts_.clear();
}

namespace {

// Forward-backward checked LK tracks prev -> cur inside the image: p0 in prev, p1 in cur.
void TrackMono(const std::vector<cv::Mat>& prev_pyr, const std::vector<cv::Mat>& pyr, const std::vector<cv::Point2f>& prev_pts,
               const StereoParams& tp, const cv::Size& size, std::vector<cv::Point2f>* p0, std::vector<cv::Point2f>* p1) {
  const cv::Size win(tp.klt_window, tp.klt_window);
  const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, tp.klt_iterations, tp.klt_eps);
  std::vector<cv::Point2f> cur = prev_pts, back = prev_pts;
  std::vector<uchar> st, st_back;
  std::vector<float> err;
  cv::calcOpticalFlowPyrLK(prev_pyr, pyr, prev_pts, cur, st, err, win, tp.klt_levels, term, cv::OPTFLOW_USE_INITIAL_FLOW);
  cv::calcOpticalFlowPyrLK(pyr, prev_pyr, cur, back, st_back, err, win, 1, term, cv::OPTFLOW_USE_INITIAL_FLOW);
  const float thr2 = static_cast<float>(tp.fb_threshold_px * tp.fb_threshold_px);
  for (size_t i = 0; i < cur.size(); ++i) {
    const cv::Point2f d = back[i] - prev_pts[i];
    if (!st[i] || !st_back[i] || d.dot(d) > thr2) continue;
    if (cur[i].x < 0 || cur[i].y < 0 || cur[i].x >= size.width || cur[i].y >= size.height) continue;
    p0->push_back(prev_pts[i]);
    p1->push_back(cur[i]);
  }
}

// The metric scale from the ground plane [m per unit], 0 when too few road points: the inlier
// tracks below the horizon in the lower image centre, where the road is, are triangulated in the
// previous frame with the unit baseline (R, t from recoverPose).
double GroundScale(const CameraModel& cam, const MonoParams& params, const cv::Matx33d& K, const cv::Mat& R,
                   const cv::Mat& t, const std::vector<cv::Point2f>& in0, const std::vector<cv::Point2f>& in1) {
  cv::Mat P0 = cv::Mat::zeros(3, 4, CV_64F), P1(3, 4, CV_64F);
  cv::Mat(K).copyTo(P0(cv::Rect(0, 0, 3, 3)));
  cv::Mat Rt(3, 4, CV_64F);
  R.copyTo(Rt(cv::Rect(0, 0, 3, 3)));
  t.copyTo(Rt(cv::Rect(3, 0, 1, 3)));
  P1 = cv::Mat(K) * Rt;
  std::vector<cv::Point2f> g0, g1;
  for (size_t i = 0; i < in0.size(); ++i) {
    const auto& p = in0[i];
    if (p.y > cam.cy + 0.35 * (cam.height - cam.cy) && std::abs(p.x - cam.cx) < 0.2 * cam.width) {
      g0.push_back(p);
      g1.push_back(in1[i]);
    }
  }
  if (static_cast<int>(g0.size()) < params.min_ground_points) return 0.0;
  cv::Mat X4f, X4;
  cv::triangulatePoints(P0, P1, g0, g1, X4f);
  X4f.convertTo(X4, CV_64F);
  std::vector<cv::Point3d> pts;
  for (int i = 0; i < X4.cols; ++i) {
    const double w = X4.at<double>(3, i);
    if (std::abs(w) < 1e-12) continue;
    const cv::Point3d X(X4.at<double>(0, i) / w, X4.at<double>(1, i) / w, X4.at<double>(2, i) / w);
    if (X.z > 0 && X.y > 0) pts.push_back(X);
  }
  if (static_cast<int>(pts.size()) < params.min_ground_points) return 0.0;
  double d = params.fit_ground_plane ? GroundPlaneDistance(pts) : 0.0;
  if (!(d > 0)) d = GroundHeightVote(pts, params.camera_pitch_rad);
  return d > 0 ? params.camera_height_m / d : 0.0;
}

// Essential matrix, pose, covariance and status of the tracks p0 -> p1 into *m; returns the tracks
// to keep (the inliers, or every track when the essential matrix fails).
std::vector<cv::Point2f> EstimateMono(const CameraModel& cam, const MonoParams& params, const std::vector<cv::Point2f>& p0,
                                      const std::vector<cv::Point2f>& p1, Motion* m) {
  std::vector<double> flow;
  for (size_t i = 0; i < p0.size(); ++i) flow.push_back(cv::norm(p1[i] - p0[i]));
  std::nth_element(flow.begin(), flow.begin() + flow.size() / 2, flow.end());
  m->parallax_px = flow[flow.size() / 2];
  m->matches = static_cast<int>(p0.size());
  const cv::Matx33d K(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  cv::Mat mask, R, t;
  const cv::Mat E = cv::findEssentialMat(p0, p1, K, cv::USAC_ACCURATE, params.ransac_confidence, params.ransac_threshold_px, mask);
  int inliers = 0;
  if (E.rows == 3 && E.cols == 3) inliers = cv::recoverPose(E, p0, p1, K, R, t, mask);
  if (inliers < params.min_inliers) {
    m->reason = "essential matrix: too few inliers";
    m->status = Status::kLost;
    return p1;
  }
  // recoverPose gives x_cur = R x_prev + t; the pose of cur in prev is (R^T, -R^T t).
  Eigen::Matrix3d Re;
  Eigen::Vector3d te;
  for (int r = 0; r < 3; ++r) {
    te[r] = t.at<double>(r);
    for (int c = 0; c < 3; ++c) Re(r, c) = R.at<double>(r, c);
  }
  m->T_prev_cur.linear() = Re.transpose();
  m->T_prev_cur.translation() = -Re.transpose() * te;
  m->inliers = inliers;
  // Approximate covariance: direction known to sigma_px / (parallax sqrt(n)), rotation to
  // sigma_px / (f sqrt(n)) (first-order, isotropic); the MCL's scale model dominates anyway.
  const double sq = std::sqrt(static_cast<double>(inliers));
  const double s_t = params.ransac_threshold_px / (std::max(m->parallax_px, 0.5) * sq);
  const double s_r = params.ransac_threshold_px / (cam.fx * sq);
  m->covariance.setZero();
  m->covariance.diagonal() << s_t * s_t, s_t * s_t, s_t * s_t, s_r * s_r, s_r * s_r, s_r * s_r;
  std::vector<cv::Point2f> in0, in1;
  for (size_t i = 0; i < p0.size(); ++i)
    if (mask.at<uchar>(static_cast<int>(i))) {
      in0.push_back(p0[i]);
      in1.push_back(p1[i]);
    }
  if (m->parallax_px < params.min_parallax_px) {
    m->status = Status::kDegraded;
    m->reason = "too little parallax";
  } else {
    m->status = inliers < params.degraded_inliers ? Status::kDegraded : Status::kOk;
    if (m->status == Status::kDegraded) m->reason = "few inliers";
  }
  if (params.camera_height_m > 0 && m->parallax_px >= params.min_parallax_px) {
    const double scale = GroundScale(cam, params, K, R, t, in0, in1);
    if (scale > 0) m->ground_scale = scale;
  }
  return in1;
}

}  // namespace

Motion MonoOdometry::Process(const cv::Mat& image, int64_t utime) {
  Motion m;
  m.utime = utime;
  m.prev_utime = have_prev_ ? prev_utime_ : 0;
  m.covariance = Matrix6d::Identity() * 1e6;
  auto lost = [&](const char* why) {
    m.status = Status::kLost;
    m.reason = why;
    return m;
  };
  const auto& tp = params_.tracking;
  if (image.empty() || image.type() != CV_8UC1) return lost("image must be a non-empty 8-bit single-channel image");
  if (camera_.width == 0) {
    camera_.width = image.cols;
    camera_.height = image.rows;
  }
  if (image.cols != camera_.width || image.rows != camera_.height) return lost("image size differs from the camera model");
  if (image.cols < 2 * tp.border_px + tp.klt_window || image.rows < 2 * tp.border_px + tp.klt_window)
    return lost("image too small");

  const cv::Size win(tp.klt_window, tp.klt_window);
  std::vector<cv::Mat> pyr;
  cv::buildOpticalFlowPyramid(image, pyr, win, tp.klt_levels, true);
  std::vector<cv::Point2f> p0, p1;
  if (have_prev_ && !prev_pts_.empty()) TrackMono(prev_pyr_, pyr, prev_pts_, tp, image.size(), &p0, &p1);
  std::vector<cv::Point2f> keep;
  if (!have_prev_) {
    m.reason = "first frame (no previous features)";
    m.status = Status::kLost;
  } else if (static_cast<int>(p0.size()) < params_.min_inliers) {
    m.reason = "too few tracks";
    m.status = Status::kLost;
  } else {
    keep = EstimateMono(camera_, params_, p0, p1, &m);
  }
  DetectBucketed(image, tp, &keep);
  prev_pts_ = keep;
  prev_pyr_.swap(pyr);
  prev_utime_ = utime;
  have_prev_ = !prev_pts_.empty();
  return m;
}

}  // namespace maploc::vo
