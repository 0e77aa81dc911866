#include "maploc/vo/stereo_odometry.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>

#include "maploc/common/error.hpp"
#include "maploc/common/stopwatch.hpp"

namespace maploc::vo {
const char* StatusName(Status s) {
  switch (s) {
    case Status::kOk: return "ok";
    case Status::kDegraded: return "degraded";
    case Status::kLost: return "lost";
  }
  return "?";
}

bool StereoParams::Validate(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (bucket_px < 8) return fail("bucket_px must be >= 8");
  if (max_per_bucket < 1) return fail("max_per_bucket must be >= 1");
  if (klt_window < 5 || klt_window > 31 || klt_window % 2 == 0) return fail("klt_window must be odd and in [5, 31]");
  if (klt_levels < 0 || klt_levels > 6 || stereo_levels < 0 || stereo_levels > 6 || tracked_stereo_levels < 0 ||
      tracked_stereo_levels > 6)
    return fail("klt_levels/stereo_levels must be in [0, 6]");
  if (fusion_frames < 1) return fail("fusion_frames must be >= 1");
  if (ransac_iterations < 1) return fail("ransac_iterations must be >= 1");
  if (!(inlier_threshold_px > 0)) return fail("inlier_threshold_px must be > 0");
  if (min_inliers < 3) return fail("min_inliers must be >= 3 (the minimal set)");
  if (!(min_disparity_px > 0) || !(max_disparity_px > min_disparity_px))
    return fail("need 0 < min_disparity_px < max_disparity_px");
  return true;
}

StereoOdometry::StereoOdometry(const CameraModel& camera, const StereoParams& params)
    : camera_(camera), params_(params), rng_(params.seed) {
  std::string err;
  if (!camera_.Validate(&err)) throw Error("vo camera model: " + err);
  if (!params_.Validate(&err)) throw Error("vo stereo params: " + err);
  lk_.window = params_.klt_window;
  lk_.iterations = params_.klt_iterations;
  lk_.eps_px = static_cast<float>(params_.klt_eps);
}

void StereoOdometry::Reset() {
  // Keeps every buffer: a reset (lost track) is followed by frames of the same size.
  have_prev_ = false;
  prev_left_.clear();
  prev_X_.clear();
  prev_count_.clear();
  velocity_ = Eigen::Isometry3d::Identity();
}

void StereoOdometry::Reserve() {
  const cv::Size size(camera_.width, camera_.height);
  if (size == reserved_size_) return;
  reserved_size_ = size;
  const size_t b = static_cast<size_t>(params_.bucket_px);
  const size_t grid = ((size.width + b - 1) / b) * ((size.height + b - 1) / b) * params_.max_per_bucket;
  max_features_ = 2 * grid;
  const size_t n = max_features_;
  for (auto* v : {&cand_.left, &cand_.guess_right, &match_.left, &match_.right, &pred_, &pred_right_, &back_})
    v->reserve(n);
  for (auto* v : {&cand_.track_of, &match_.track, &match_.obs_next, &inliers_, &count_, &prev_count_}) v->reserve(n);
  for (auto* v : {&status_, &status_back_, &drop_, &is_inlier_}) v->reserve(n);
  match_.X.reserve(n);
  prev_X_.reserve(n);
  prev_left_.reserve(n);
  match_.obs.reserve(n);
  match_.flow.reserve(n);
  flow_sorted_.reserve(n);
  ransac_.Reserve(n);
}

bool EstimateMotionRansac(const CameraModel& camera_, const std::vector<StereoObservation>& obs,
                          const Eigen::Isometry3d& T_guess, const StereoParams& params_, std::mt19937* rng,
                          std::vector<int>* inliers, PoseSolverResult* final_result, RansacWorkspace* workspace) {
  const int n = static_cast<int>(obs.size());
  if (n < 3) return false;
  RansacWorkspace local;
  RansacWorkspace& ws = workspace ? *workspace : local;
  const double thr2 = params_.inlier_threshold_px * params_.inlier_threshold_px;
  std::vector<int>& best = ws.best;
  std::vector<int>& cur = ws.cur;
  best.clear();
  cur.clear();
  auto score = [&](const Eigen::Isometry3d& Tm, std::vector<int>* in) {
    in->clear();
    const Eigen::Matrix3d Rt = Tm.linear().transpose();
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d Xc = Rt * (obs[i].X_prev - Tm.translation());
      if (Xc.z() < 0.1) continue;
      if ((ProjectStereo(camera_, Xc) - obs[i].z).squaredNorm() < thr2) in->push_back(i);
    }
  };
  // The prediction itself is hypothesis 0: on smooth driving it is often already the consensus.
  score(T_guess, &best);
  Eigen::Isometry3d T_best = T_guess;
  std::uniform_int_distribution<int> pick(0, n - 1);
  int needed = params_.ransac_iterations;
  std::vector<int>& sample = ws.sample;
  sample.resize(3);
  for (int it = 0; it < needed && it < params_.ransac_iterations; ++it) {
    sample[0] = pick(*rng);
    do sample[1] = pick(*rng); while (sample[1] == sample[0]);
    do sample[2] = pick(*rng); while (sample[2] == sample[0] || sample[2] == sample[1]);
    const auto hyp = SolvePose(camera_, obs, sample, T_guess, 10, 1e-6);
    if (!hyp.T_prev_cur.matrix().allFinite()) continue;
    score(hyp.T_prev_cur, &cur);
    if (cur.size() > best.size()) {
      best.swap(cur);
      T_best = hyp.T_prev_cur;
      // Adaptive bound: iterations for 99.9 % confidence of one all-inlier sample.
      const double w = double(best.size()) / n, w3 = w * w * w;
      if (w3 > 0.999999) needed = 0;
      else if (w3 > 1e-9) needed = static_cast<int>(std::ceil(std::log(1e-3) / std::log(1.0 - w3)));
    }
  }
  if (static_cast<int>(best.size()) < params_.min_inliers) return false;
  // Refine on the consensus, re-select the inliers with the refined motion, refine again.
  PoseSolverResult r = SolvePose(camera_, obs, best, T_best, 30, 1e-8);
  for (int round = 0; round < 2; ++round) {
    score(r.T_prev_cur, &cur);
    if (static_cast<int>(cur.size()) < params_.min_inliers) return false;
    best.swap(cur);
    r = SolvePose(camera_, obs, best, r.T_prev_cur, 30, 1e-8);
  }
  if (!r.T_prev_cur.matrix().allFinite()) return false;
  inliers->assign(best.begin(), best.end());
  *final_result = r;
  return r.converged;
}

const char* StereoOdometry::CheckInput(const cv::Mat& left, const cv::Mat& right) {
  if (left.empty() || right.empty()) return "empty image";
  if (left.type() != CV_8UC1 || right.type() != CV_8UC1) return "images must be 8-bit single channel";
  if (left.size() != right.size()) return "left and right image sizes differ";
  if (camera_.width == 0) {
    camera_.width = left.cols;
    camera_.height = left.rows;
  }
  if (left.cols != camera_.width || left.rows != camera_.height) return "image size differs from the camera model";
  const int min_side = 2 * params_.border_px + params_.klt_window;
  if (left.cols < min_side || left.rows < min_side) return "image too small";
  return nullptr;
}

void StereoOdometry::TrackPrevious() {
  Candidates& c = cand_;
  if (!have_prev_ || prev_left_.empty()) return;
  // CheckInput made the camera's size that of the current images.
  const float w = static_cast<float>(camera_.width), h = static_cast<float>(camera_.height);
  auto inside = [&](const cv::Point2f& p) { return p.x >= 0 && p.y >= 0 && p.x < w && p.y < h; };
  const size_t n = prev_left_.size();
  pred_.resize(n);
  pred_right_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d Xc = velocity_.linear().transpose() * (prev_X_[i] - velocity_.translation());
    if (Xc.z() > 0.1) {
      const Eigen::Vector4d z = ProjectStereo(camera_, Xc);
      pred_[i] = cv::Point2f(float(z[0]), float(z[1]));
      pred_right_[i] = cv::Point2f(float(z[2]), float(z[3]));
    } else {
      pred_[i] = prev_left_[i];
      pred_right_[i] = prev_left_[i];
    }
  }
  status_.resize(n);
  TrackLk(prev_pyr_, cur_pyr_, prev_left_.data(), pred_.data(), status_.data(), n, params_.klt_levels, lk_);
  if (params_.fb_threshold_px > 0) {
    back_.assign(prev_left_.begin(), prev_left_.end());
    status_back_.resize(n);
    // The backward track starts at the exact answer, so it needs no coarse level.
    TrackLk(cur_pyr_, prev_pyr_, pred_.data(), back_.data(), status_back_.data(), n, 1, lk_);
    const float thr2 = static_cast<float>(params_.fb_threshold_px * params_.fb_threshold_px);
    for (size_t i = 0; i < n; ++i) {
      const cv::Point2f dd = back_[i] - prev_left_[i];
      if (!status_back_[i] || dd.dot(dd) > thr2) status_[i] = 0;
    }
  }
  for (size_t i = 0; i < n; ++i) {
    if (!status_[i] || !inside(pred_[i])) continue;
    // Shift the right-image prediction by the tracked left position (keeps the predicted disparity).
    const float disp = pred_[i].x - pred_right_[i].x;
    const cv::Point2f p = pred_[i];
    c.left.push_back(p);
    c.guess_right.push_back(cv::Point2f(p.x - std::max(disp, 0.0f), p.y));
    c.track_of.push_back(static_cast<int>(i));
  }
}

void StereoOdometry::MatchStereo() {
  Candidates& c = cand_;
  StereoMatches& s = match_;
  // Tracked features start at their predicted disparity and need no coarse levels; new ones
  // start at zero disparity and need the pyramid.
  status_.resize(c.left.size());
  TrackLk(cur_pyr_, right_pyr_, c.left.data(), c.guess_right.data(), status_.data(), c.tracked,
          params_.tracked_stereo_levels, lk_);
  TrackLk(cur_pyr_, right_pyr_, c.left.data() + c.tracked, c.guess_right.data() + c.tracked,
          status_.data() + c.tracked, c.left.size() - c.tracked, params_.stereo_levels, lk_);
  for (size_t i = 0; i < c.left.size(); ++i) {
    if (!status_[i]) continue;
    const cv::Point2f& l = c.left[i];
    const cv::Point2f& r = c.guess_right[i];
    const double disp = l.x - r.x;
    if (std::abs(r.y - l.y) > params_.stereo_row_tolerance_px) continue;
    if (disp > params_.max_disparity_px) continue;
    Eigen::Vector3d X;
    if (!Triangulate(camera_, l.x, 0.5 * (l.y + r.y), r.x, params_.min_disparity_px, &X)) continue;
    const int k = c.track_of[i];
    if (k >= 0) {
      StereoObservation o;
      o.X_prev = prev_X_[k];
      o.z = {l.x, l.y, r.x, r.y};
      o.weight = params_.reweighting ? 1.0 / (std::abs(l.x - camera_.cx) / std::abs(camera_.cx) + 0.05) : 1.0;
      if (params_.far_disparity_px > 0 && disp < params_.far_disparity_px)
        o.weight *= (disp * disp) / (params_.far_disparity_px * params_.far_disparity_px);
      s.obs.push_back(o);
      s.obs_next.push_back(static_cast<int>(s.left.size()));
      const cv::Point2f dl = l - prev_left_[k];
      s.flow.push_back(std::sqrt(dl.dot(dl)));
    }
    s.left.push_back(l);
    s.right.push_back(r);
    s.X.push_back(X);
    s.track.push_back(k);
  }
}

const char* StereoOdometry::EstimateMotion(Motion* m) {
  const StereoMatches& s = match_;
  if (!have_prev_) return "first frame (no previous features)";
  if (static_cast<int>(s.obs.size()) < params_.min_inliers) return "too few circular matches";
  PoseSolverResult fin;
  if (!EstimateMotionRansac(camera_, s.obs, velocity_, params_, &rng_, &inliers_, &fin, &ransac_))
    return "motion estimation failed (too few inliers or no convergence)";
  m->T_prev_cur = fin.T_prev_cur;
  m->inliers = static_cast<int>(inliers_.size());
  m->reproj_rms_px = fin.rms_px;
  // Residual variance per unit weight, floored: frame-to-frame reprojection alone is optimistic.
  const int dof = std::max(1, 4 * fin.used - 6);
  const double s2 = std::max(fin.chi2 / dof, params_.pixel_sigma_floor_px * params_.pixel_sigma_floor_px);
  m->covariance = s2 * fin.information.inverse();
  is_inlier_.assign(s.obs.size(), 0);
  for (int i : inliers_) is_inlier_[i] = 1;
  for (size_t i = 0; i < s.obs.size(); ++i)
    if (!is_inlier_[i]) drop_[s.obs_next[i]] = 1;  // a track inconsistent with the motion is not kept
  velocity_ = fin.T_prev_cur;
  const bool few = m->inliers < params_.degraded_inliers;
  m->status = (few || m->reproj_rms_px > params_.degraded_rms_px) ? Status::kDegraded : Status::kOk;
  if (m->status == Status::kDegraded) m->reason = few ? "few inliers" : "large reprojection error";
  return nullptr;
}

void StereoOdometry::FuseDisparities(const Eigen::Isometry3d& T) {
  // The previous point seen through the motion is an independent measurement of the current
  // disparity; averaging n frames divides its variance by n and removes most of the 1/d bias of
  // far points' triangulated depth.
  StereoMatches* s = &match_;
  const Eigen::Matrix3d Rt = T.linear().transpose();
  for (size_t j = 0; j < s->left.size(); ++j) {
    const int k = s->track[j];
    if (k < 0 || drop_[j]) continue;
    const Eigen::Vector3d Xp = Rt * (prev_X_[k] - T.translation());
    if (Xp.z() < 0.1) continue;
    const Eigen::Vector4d zp = ProjectStereo(camera_, Xp);
    const int n = std::min(prev_count_[k], params_.fusion_frames - 1);
    const cv::Point2f& l = s->left[j];
    const cv::Point2f& r = s->right[j];
    const double d_meas = l.x - r.x, d_pred = zp[0] - zp[2];
    const double d = (n * d_pred + d_meas) / (n + 1);
    Eigen::Vector3d X;
    if (Triangulate(camera_, l.x, 0.5 * (l.y + r.y), l.x - d, params_.min_disparity_px, &X)) {
      s->X[j] = X;
      count_[j] = n + 1;
    }
  }
}

void StereoOdometry::KeepTracks() {
  const StereoMatches& s = match_;
  // At most one full grid of tracks survives, so a frame never holds more than max_features_.
  const size_t cap = max_features_ / 2;
  prev_left_.clear();
  prev_X_.clear();
  prev_count_.clear();
  for (size_t i = 0; i < s.left.size() && prev_left_.size() < cap; ++i) {
    if (drop_[i]) continue;
    prev_left_.push_back(s.left[i]);
    prev_X_.push_back(s.X[i]);
    prev_count_.push_back(count_[i]);
  }
}

Motion StereoOdometry::Process(const cv::Mat& left, const cv::Mat& right, int64_t utime) {
  // Profiling only (never used by the algorithm): thread CPU time, meaningful on a loaded core.
  ThreadCpuStopwatch total, phase;
  profile_ = StereoProfile{};
  Motion m;
  m.utime = utime;
  m.prev_utime = have_prev_ ? prev_utime_ : 0;
  m.T_prev_cur = velocity_;
  m.covariance = Matrix6d::Identity() * 1e6;  // no information unless estimated
  auto lost = [&](const char* why) {
    m.status = Status::kLost;
    m.reason = why;
    profile_.total_ms = total.ElapsedMs();
    return m;
  };
  if (const char* why = CheckInput(left, right)) return lost(why);
  Reserve();

  // Pyramids with a border that holds the LK template and its gradient margin.
  const int levels = std::max(params_.klt_levels, params_.stereo_levels);
  const int border = params_.klt_window / 2 + 3;
  cur_pyr_.Build(left, levels, border);
  right_pyr_.Build(right, levels, border);
  profile_.pyramid_ms = phase.ElapsedMs();
  phase.Restart();

  Candidates& c = cand_;
  c.left.clear();
  c.guess_right.clear();
  c.track_of.clear();
  TrackPrevious();
  profile_.track_ms = phase.ElapsedMs();
  phase.Restart();

  // 2. New features in empty buckets.
  c.tracked = c.left.size();
  const bool half = params_.detect_half_resolution && cur_pyr_.levels() > 1;
  detector_.Detect(left, params_, &c.left, half ? cur_pyr_.Level(1) : cv::Mat());
  for (size_t i = c.tracked; i < c.left.size(); ++i) {
    c.guess_right.push_back(c.left[i]);
    c.track_of.push_back(-1);
  }
  profile_.detect_ms = phase.ElapsedMs();
  phase.Restart();
  if (c.left.empty()) {
    Reset();
    return lost("no features (textureless or black image)");
  }

  StereoMatches& s = match_;
  for (auto* v : {&s.left, &s.right}) v->clear();
  s.X.clear();
  s.track.clear();
  s.obs.clear();
  s.obs_next.clear();
  s.flow.clear();
  MatchStereo();
  profile_.stereo_ms = phase.ElapsedMs();
  phase.Restart();

  m.matches = static_cast<int>(s.obs.size());
  if (!s.flow.empty()) {
    flow_sorted_.assign(s.flow.begin(), s.flow.end());
    std::nth_element(flow_sorted_.begin(), flow_sorted_.begin() + flow_sorted_.size() / 2, flow_sorted_.end());
    m.parallax_px = flow_sorted_[flow_sorted_.size() / 2];
  }
  drop_.assign(s.left.size(), 0);
  count_.assign(s.left.size(), 1);
  if (const char* why = EstimateMotion(&m)) {
    m.status = Status::kLost;
    m.reason = why;
    if (have_prev_) velocity_ = Eigen::Isometry3d::Identity();  // a stale prediction would mislead the next match
  } else if (params_.fusion_frames > 1) {
    FuseDisparities(m.T_prev_cur);
  }
  KeepTracks();
  m.features = static_cast<int>(prev_left_.size());
  prev_pyr_.swap(cur_pyr_);
  prev_utime_ = utime;
  have_prev_ = !prev_left_.empty();
  profile_.estimate_ms = phase.ElapsedMs();
  profile_.total_ms = total.ElapsedMs();
  return m;
}

}  // namespace maploc::vo
